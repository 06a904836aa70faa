"""wheelgym.paper: the dimensionless free motion of §2.3 and the gyrowheel's β-loop of §5,
against the digest (§1.4, §3.B, §3.G)."""

from __future__ import annotations

import numpy as np
import pytest

from wheelgym import ConfigError, paper


def test_free_motion_runs_and_its_lyapunov_exponents():
    # Fig. 2.9: a limit cycle (largest exponent 0); fig. 2.12: irregular (largest > 0).
    t, xi = paper.free_motion(0.53, 2.2, -1.98, [-1.88, 0.1, 0, 0], 50.0, every=0.5)
    assert t.shape == (101,) and xi.shape == (101, 4) and t[-1] == pytest.approx(50.0)
    np.testing.assert_allclose(xi[0], [-1.88, 0.1, 0, 0])
    l1, l2 = paper.lyapunov_exponents(0.53, 2.2, -1.98, [-1.88, 0.1, 0, 0], 500, 1500)
    assert abs(l1) < 5e-3 and l2 < -0.05
    l1, l2 = paper.lyapunov_exponents(0.5, 8.0, -16.3, [-16.2, 0.1, 0, 0], 500, 1500)
    assert l1 > 0.04 and abs(l2) < 5e-3
    with pytest.raises(ConfigError, match="tau >= 0"):
        paper.free_motion(-0.1, 1.0, -1.0, [0, 0, 0, 0], 1.0)
    with pytest.raises(ConfigError, match="finite"):
        paper.lyapunov_exponents(0.5, 1.0, -1.0, [np.nan, 0, 0, 0])
    with pytest.raises(ConfigError, match="tau > 0"):
        paper.lyapunov_exponents(0.0, 1.0, -1.0, [0, 0, 0, 0])


def test_the_reduced_model_and_the_stability_regions():
    # (2.38)-(2.39): at nu = 1, alpha = -2 the run ends on (-nu, sqrt(-alpha-nu)) = (-1, 1).
    _, xi = paper.free_motion(0.0, 1.0, -2.0, [-2.0, 0.1, 0, 0], 200.0, every=1.0)
    np.testing.assert_allclose(xi[-1], [-1.0, 1.0, -1.0, -1.0], atol=1e-9)
    # Fig. 2.7: (2.41) says the straight motion is stable iff alpha > -1/tau and alpha > -nu;
    # the circles (2.37) exist only below -nu.
    taus, alphas = np.array([0.1, 0.5, 2.0]), np.array([-3.0, -1.2, -0.8, 0.5])
    a = paper.stability_abscissa(taus, 1.0, alphas)
    assert a.shape == (4, 3)
    want = (alphas[:, None] > -1 / taus[None, :]) & (alphas[:, None] > -1.0)
    np.testing.assert_array_equal(a < 0, want)
    c = paper.stability_abscissa(taus, 1.0, alphas, circling=True)
    assert np.isnan(c[2:]).all() and not np.isnan(c[:2]).any()


def test_the_gyrowheel_tilt_grows_below_the_corrected_bound_and_decays_above():
    # §3.G at rest: k5 = 30.959 (above the printed 29.63, below the corrected 32.29) falls;
    # k5 = 32.615 holds.
    t, tilt = paper.gyrowheel_tilt(0.0, 0.5, 30.959, t_end=20.0)
    assert np.abs(tilt).max() > 0.5 and t[-1] < 20.0  # fallen before the end
    t, tilt = paper.gyrowheel_tilt(0.0, 0.5, 32.615, t_end=20.0)
    assert t[-1] == pytest.approx(20.0) and np.abs(tilt[t > 18]).max() < 0.1 * np.abs(tilt[t < 1]).max()
    with pytest.raises(ConfigError, match="t_end"):
        paper.gyrowheel_tilt(0.0, 0.5, 32.0, t_end=-1.0)


def test_the_path_of_a_on_the_circle_has_the_radius_of_2_39():
    # On (2.37) at (tau, nu, alpha) = (0.1, 1, -1.5), xi* = (-1, sqrt(0.5), -0.5, -sqrt(0.5)):
    # A circles with |R_A| = |L_h xi1*/(Psi_h xi2*)| = sqrt(J/m) |xi1*/xi2*| for the realized robot.
    w = np.sqrt(0.5)
    psi_h, l_h = paper.realized_scales(0.1, 1.0)
    _, path = paper.path_of_a(0.1, 1.0, -1.5, [-1.0, w, -0.5, -w], 30.0)
    radius = abs(l_h * -1.0 / (psi_h * w))
    # Three points far apart on the path fix its circle.
    p, q, r = path[0, :2], path[len(path) // 3, :2], path[2 * len(path) // 3, :2]
    a, b, c = np.linalg.norm(q - p), np.linalg.norm(r - q), np.linalg.norm(p - r)
    area2 = abs((q - p)[0] * (r - p)[1] - (r - p)[0] * (q - p)[1])
    assert a * b * c / (2 * area2) == pytest.approx(radius, rel=1e-8)
    with pytest.raises(ConfigError, match="tau > 0"):
        paper.path_of_a(0.0, 1.0, -1.5, [-1.0, w, 0, 0], 1.0)
