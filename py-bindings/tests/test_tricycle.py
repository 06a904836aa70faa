"""The tricycle with a caster wheel of §2.1 from Python (wheelgym.tricycle): the singular points
of (2.16) and the fate of a grid of starts against the digest's §3.D, energy conservation of
the Maggi equations (2.8), the physical parameters' link to p1 … p5, bad input, the portrait."""

from __future__ import annotations

import numpy as np
import pytest

from wheelgym import ConfigError, tricycle
from wheelgym.tricycle import PAPER_P, Tricycle


def test_the_singular_points_are_the_digests():
    want = {"P1": ((0, 0), (-0.66839, 3.45339), "saddle"), "P2": ((0, np.pi), (-3.45963, -0.66737), "stable node"),
            "P3": ((np.pi, np.pi), (0.66737, 3.45963), "unstable node"), "P4": ((np.pi, 0), (-3.45339, 0.66839), "saddle")}
    pts = tricycle.singular_points(PAPER_P)
    assert [pt["name"] for pt in pts] == ["P1", "P2", "P3", "P4"]
    for pt in pts:
        at, ev, kind = want[pt["name"]]
        assert np.allclose(pt["at"], at) and pt["kind"] == kind
        np.testing.assert_allclose(np.sort(pt["eigenvalues"].real), ev, atol=5e-6)
        assert np.all(pt["eigenvalues"].imag == 0)
    np.testing.assert_allclose(pts[0]["jacobian"], [[-1.335, 0.456], [-7, 4.12]], atol=5e-4)


def test_80_of_81_grid_trajectories_end_at_the_stable_node():
    """The digest's §3.D: from a 9 x 9 grid of cell centres on the torus, every trajectory but
    the one that starts exactly at the saddle P1 ends at P2 (alpha = 0, beta = pi)."""
    g = (np.arange(9) - 4) * (2 * np.pi / 9)  # cell centres, with 0 exact
    starts = np.array([[a, b] for a in g for b in g])
    ends = tricycle.wrap(tricycle.trajectories(starts, PAPER_P, tau=60.0)[:, -1])
    at_p2 = (np.abs(ends[:, 0]) < 1e-6) & (np.abs(np.abs(ends[:, 1]) - np.pi) < 1e-6)
    assert at_p2.sum() == 80
    (other,) = np.flatnonzero(~at_p2)
    assert np.all(starts[other] == 0.0)


def test_free_motion_conserves_energy_and_the_balanced_robot_reduces_to_2_16():
    robot = Tricycle.example()
    c = robot.coefficients()
    assert abs(c["a25"]) > 1e-3  # the example as given: (2.12) does not hold
    run = robot.simulate(speed=0.6, yaw_rate=1.5, fork_angle=0.8, t=5.0, dt=2.5e-4)
    assert np.max(np.abs(run["energy"] / run["energy"][0] - 1)) < 1e-9
    balanced = robot.balanced()
    cb = balanced.coefficients()
    assert abs(cb["a12"]) < 1e-15 and abs(cb["a25"]) < 1e-12
    p = balanced.p
    assert abs(p[1] * p[4] - p[2] * p[3]) < 1e-12 * abs(p[1] * p[4])  # the digest's identity
    # (2.15): a0 and alpha from (V, Omega); (2.16) in tau = t a0 / sqrt(a22).
    v0, w0, b0 = 0.4, -0.9, 2.5
    run = balanced.simulate(speed=v0, yaw_rate=w0, fork_angle=b0, t=2.0, dt=1e-4)
    a0 = np.sqrt(cb["a11"] * v0 ** 2 + cb["a22"] * w0 ** 2)
    alpha = np.arctan2(np.sqrt(cb["a22"]) * run["yaw_rate"], np.sqrt(cb["a11"]) * run["speed"])
    dtau = 1e-4 * a0 / np.sqrt(cb["a22"])
    red = tricycle.trajectories(np.array([[alpha[0], b0]]), p, tau=20000 * dtau, dtau=dtau)[0]
    np.testing.assert_allclose(tricycle.wrap(alpha - red[:, 0]), 0, atol=1e-8)
    np.testing.assert_allclose(tricycle.wrap(run["fork_angle"] - red[:, 1]), 0, atol=1e-8)


def test_moments_drive_it():
    """Equal wheel moments from rest: the robot speeds up straight, the fork stays trailing."""
    run = Tricycle.example().balanced().simulate(t=2.0, moments=(0.0, 0.1, 0.1, 0.0))
    assert run["speed"][-1] > 0.05 and abs(run["yaw_rate"][-1]) < 1e-12 and abs(run["fork_angle"][-1]) < 1e-12
    assert run["x"][-1] > 0 and abs(run["y"][-1]) < 1e-12


@pytest.mark.parametrize("edit, words", [
    ({"wheel_base": 1.0}, ["unknown parameter", "wheel_base"]),
    ({"trail": 0.0}, ["trail", "> 0"]),
    ({"mass": [1.0, 2.0]}, ["mass", "5"]),
    ({"com_offset": float("nan")}, ["com_offset", "finite"]),
])
def test_bad_parameters_are_config_errors_naming_them(edit, words):
    params = {**Tricycle.example().params(), **edit}
    with pytest.raises(ConfigError) as e:
        tricycle._native.tricycle_coefficients(params)
    for w in words:
        assert w in str(e.value)
    with pytest.raises(ConfigError, match="p1"):
        tricycle.singular_points((1.0, 2.0))


def test_the_phase_portrait_draws_the_flow_and_the_points(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    ax = tricycle.phase_portrait(grid=5, tau=10.0)
    labels = [t.get_text() for t in ax.texts]
    assert labels == ["P1 saddle", "P2 stable node", "P3 unstable node", "P4 saddle"]
    ax.figure.savefig(tmp_path / "portrait.png")
    assert (tmp_path / "portrait.png").stat().st_size > 10_000
