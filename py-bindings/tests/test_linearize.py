"""``venv.linearize``: linear models of every environment's own dynamics, as python-control
objects (issue 13, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

import wheelgym
from wheelgym.linear import LinearModel

REAL_ENVS = ["LineFollow-v0", "Snake-v0", "Gyrowheel-v0"]


@pytest.mark.parametrize("env_id", REAL_ENVS)
def test_every_env_linearizes_about_its_state_and_its_equilibrium(env_id):
    venv = wheelgym.make_vec(env_id, 3, seed=1)
    venv.reset(seed=1)
    for _ in range(20):
        venv.step(venv.baseline_actions())
    assert venv.equilibria, env_id
    for about, speed in [("current", None), (venv.equilibria[0], 0.5)]:
        models = venv.linearize(about, speed)
        assert len(models) == 3
        for m in models:
            assert isinstance(m, LinearModel) and m.about == about
            n, k, q = len(m.state_names), len(m.input_names), len(m.output_names)
            assert m.a.shape == (n, n) and m.b.shape == (n, k) and m.c.shape == (q, n) and m.d.shape == (q, k)
            assert m.x0.shape == (n,) and m.u0.shape == (k,) and m.y0.shape == (q,)
            assert k == len(venv.action_names) and m.action_scale.shape == (k,)
            assert np.isfinite(m.a).all() and np.isfinite(m.b).all()
            assert m.dt == venv.control_period
    venv.close()


def test_the_gyrowheel_lateral_block_is_5_5_with_the_papers_eigenvalues_in_python_control():
    """About ``upright`` at rest the lateral block (ψ̇, θ, θ̇, β̇, β) has the open-loop
    eigenvalues of the shipped robot (0, ±5.67086, ±143.20708i: §3.G's, with the pinion where it
    is); python-control gives the same poles, its controllability matrix has rank 4 (the first
    integral), and an LQR gain from it stabilizes the linear closed loop."""
    control = pytest.importorskip("control")
    venv = wheelgym.make_vec("Gyrowheel-v0", 1)
    venv.reset(seed=0)
    (m,) = venv.linearize("upright", speed=0.0)
    lat = m.select(["heading_rate", "tilt", "tilt_rate", "precession_rate", "precession_angle"], ["precession_torque"])
    ev = np.sort_complex(lat.eigenvalues())
    want = np.sort_complex(np.array([0, 5.67086, -5.67086, 143.20708j, -143.20708j]))
    assert np.allclose(ev, want, atol=1e-4), ev
    sys = lat.to_statespace()
    assert np.allclose(np.sort_complex(control.poles(sys)), ev, atol=1e-9)
    def conditioning(a, b):
        # |det| of the controllability matrix over the product of its columns' norms: 0 for a
        # singular one, whatever the columns' scales.
        k = control.ctrb(a, b)
        return abs(np.linalg.det(k)) / np.prod(np.linalg.norm(k, axis=0))

    assert conditioning(sys.A, sys.B) < 1e-10  # the first integral: not controllable
    # LQR on the controllable part: on the first integral's level set (C = 0) the yaw rate is
    # ψ̇ = ((H + g12) θ + H β)/a11 (row 0 of A), which reduces the block to (θ, θ̇, β̇, β).
    a, b = lat.a, lat.b
    psi = np.zeros(4)
    p = venv.params()
    psi[0] = (p["H"][0]) / p["a11"][0]  # θ: (H + g12)/a11 with g12 = 0 at rest
    psi[3] = p["H"][0] / p["a11"][0]  # β
    a_red = a[1:, 1:] + np.outer(a[1:, 0], psi)
    b_red = b[1:]
    assert conditioning(a_red, b_red) > 1e-6
    q = np.diag([10.0, 1.0, 0.1, 1.0])
    k, _, poles = control.lqr(a_red, b_red, q, np.array([[1.0]]))
    assert (np.real(poles) < 0).all(), poles
    # The full block under u = −K (θ, θ̇, β̇, β): stable but for the first integral's λ = 0.
    full = a - b @ np.hstack([[[0.0]], k])
    ev = np.linalg.eigvals(full)
    assert np.sum(np.abs(ev) < 1e-6) == 1 and (np.real(ev[np.abs(ev) >= 1e-6]) < 0).all(), ev
    venv.close()


def test_discrete_models_are_the_zero_order_hold_sampling():
    control = pytest.importorskip("control")
    venv = wheelgym.make_vec("LineFollow-v0", 1)
    venv.reset(seed=0)
    (m,) = venv.linearize("straight", speed=0.5)
    ad, bd = m.discretize()
    sysd = m.to_statespace(discrete=True)
    assert sysd.dt == m.dt
    assert np.allclose(sysd.A, ad) and np.allclose(sysd.B, bd)
    # The sampled step of one period from a small perturbation equals the continuous
    # solution's (integrated finely with the input held).
    x = np.zeros(len(m.state_names))
    x[4] = 0.1  # yaw rate
    u = np.array([0.5, -0.5])
    steps = 2000
    h = m.dt / steps
    xc = x.copy()
    for _ in range(steps):
        k1 = m.a @ xc + m.b @ u
        k2 = m.a @ (xc + 0.5 * h * k1) + m.b @ u
        k3 = m.a @ (xc + 0.5 * h * k2) + m.b @ u
        k4 = m.a @ (xc + h * k3) + m.b @ u
        xc = xc + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.allclose(ad @ x + bd @ u, xc, rtol=1e-6, atol=1e-9)
    # Names carry over to python-control.
    assert list(sysd.state_labels) == m.state_names and list(sysd.input_labels) == m.input_names
    venv.close()


def test_bad_operating_points_are_value_errors_and_the_env_goes_on():
    venv = wheelgym.make_vec("Gyrowheel-v0", 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match='"current", "upright"'):
        venv.linearize("straight")
    with pytest.raises(ValueError, match="speed"):
        venv.linearize("current", speed=1.0)
    with pytest.raises(ValueError, match="finite"):
        venv.linearize("upright", speed=float("nan"))
    venv.step(venv.baseline_actions())
    assert len(venv.linearize()) == 2
    venv.close()


def test_the_server_backend_gives_the_same_models_bit_for_bit():
    """Through the env server the models come from the server's batch (one request per env):
    equal to the in-process ones for the same seed and steps, and the same errors."""
    models = {}
    for backend in ["inprocess", "server"]:
        venv = wheelgym.make_vec("Gyrowheel-v0", 3, backend=backend, seed=4)
        try:
            venv.reset(seed=4)
            for _ in range(30):
                venv.step(venv.baseline_actions())
            assert venv.equilibria == ["upright"]
            models[backend] = venv.linearize() + venv.linearize("upright", speed=0.7)
            with pytest.raises(ValueError, match='"current", "upright"'):
                venv.linearize("straight")
            venv.step(venv.baseline_actions())
        finally:
            venv.close()
    for a, b in zip(models["inprocess"], models["server"]):
        for name in ["a", "b", "c", "d", "x0", "u0", "y0", "action_scale"]:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        assert a.state_names == b.state_names and a.about == b.about
