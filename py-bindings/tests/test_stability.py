"""Stability maps (issue 13, item 4): the simulated region beside the linearization's and the
paper's boundary, for the ruler law (critical h_B of the digest §1.7) and the gyrowheel's
β-loop (the corrected (5.6))."""

from __future__ import annotations

import numpy as np
import pytest

import wheelgym
from wheelgym.errors import ConfigError

pytest.importorskip("scipy")


def critical_h(v0: float, k2: float) -> float:
    """The digest's §1.7 critical ruler distance for the shipped robot (L -> 0):
    J V0 / (m1 a V0 + k_Omega + 2 k2 g), k = n c / r, g = k l / R, k_Omega = 2 k^2 l^2 / R."""
    n, c, r, l, big_r = 19.0, 0.045, 0.075, 0.17, 1.9
    j, m1, a = 0.21908512066666666, 7.0, -0.08
    k = n * c / r
    return j * v0 / (m1 * a * v0 + 2 * k * k * l * l / big_r + 2 * k2 * k * l / big_r)


def test_the_ruler_law_map_follows_the_critical_ruler_distance():
    """On a straight line from 2 cm off it: the continuous linear loop's edge in ruler distance
    lies within one grid step (4 mm) of the digest's critical h_B (the L -> 0 formula) at every
    speed; the simulation keeps the line wherever the loop sampled at the control period is
    stable, and loses it wherever that loop grows fast enough to carry the 2 cm start past the
    ruler's 8 cm half length within the 10 s episode (rate > ln 4 / 10 s, with 1.5x for the
    transient). Between the two, a slowly growing loop may last the episode: a finite-time
    verdict."""
    speeds = np.array([0.5, 1.0, 1.6])
    hs = np.linspace(0.004, 0.10, 25)
    step = hs[1] - hs[0]
    m = wheelgym.stability_map("LineFollow-v0", x=("speed", speeds), y=("ruler[0].distance", hs), envs_per_point=2)
    assert m.simulated.shape == (25, 3) and m.linear.shape == (25, 3)
    k2 = 1.0
    for j, v in enumerate(speeds):
        hc = critical_h(v, k2)
        lin_edge = hs[np.argmax(m.linear[:, j] < 0)]
        assert abs(lin_edge - hc) <= step, (v, hc, lin_edge)
    assert (m.simulated[m.linear_sampled < 0] == 1.0).all()
    assert (m.simulated[m.linear_sampled > 1.5 * np.log(4.0) / 10.0] == 0.0).all()
    assert (m.linear_sampled > 1.5 * np.log(4.0) / 10.0).sum() >= 10, "the grid reaches well into the unstable side"
    (label,) = m.theory
    assert "critical h_B" in label
    curve = m.theory[label]
    assert np.allclose(curve["y"], [critical_h(v, k2) for v in curve["x"]], rtol=1e-9)
    assert m.agreement() > 0.9


def test_the_gyrowheel_map_is_bounded_by_the_corrected_5_6():
    """k4 x k5 at rest: nothing balances below the corrected (5.6) bound (32.16 N m/rad for
    the shipped robot), the default k4 = 2 balances above it, and the simulation agrees with
    the loop sampled at 10 ms (a saturated limit cycle at large k4 counts as unstable)."""
    k5s = np.array([20.0, 29.0, 31.0, 34.0, 50.0, 70.0])
    k4s = np.array([0.2, 1.0, 2.0, 3.4])
    m = wheelgym.stability_map("Gyrowheel-v0", x=("k5", k5s), y=("k4", k4s), envs_per_point=2)
    labels = list(m.theory)
    corrected = next(lbl for lbl in labels if lbl.startswith("corrected"))
    bound = m.theory[corrected]["x"][0]
    assert bound == pytest.approx(32.16, abs=0.01)
    assert (m.simulated[:, k5s < bound] == 0).all() and (m.linear[:, k5s < bound] > 0).all()
    assert (m.simulated[k4s.tolist().index(2.0), k5s > bound] == 1).all()
    assert (m.linear[:, k5s > bound] < 0).all(), "the continuous loop is stable above the bound"
    assert m.agreement() >= 0.95


def test_maps_over_any_gain_pair_and_their_errors(tmp_path):
    m = wheelgym.stability_map("Snake-v0", x=("gain", [50.0, 150.0]), y=("damping", [0.5, 1.0]), envs_per_point=1,
                               overrides={"task.time_limit": 2.0}, out=tmp_path)
    assert m.simulated.shape == (2, 2) and m.linear is not None and (tmp_path / "stability_map.png").exists()
    with pytest.raises(ConfigError, match="axis 'k9'"):
        wheelgym.stability_map("LineFollow-v0", x=("k9", [1, 2]), y=("gain", [1, 2]))
    with pytest.raises(ConfigError, match="at least two values"):
        wheelgym.stability_map("LineFollow-v0", x=("gain", [1]), y=("damping", [1, 2]))
    with pytest.raises(ConfigError, match="both axes"):
        wheelgym.stability_map("LineFollow-v0", x=("gain", [1, 2]), y=("gain", [1, 2]))
