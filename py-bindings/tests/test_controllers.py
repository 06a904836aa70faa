"""Controllers inside the batch and ``venv.evaluate`` (issue 13, item 2): per-env gains, state
feedback from python-control's LQR, and closed-loop episodes bit-identical to stepping the
same controller from Python."""

from __future__ import annotations

import numpy as np
import pytest

import wheelgym
from wheelgym.control import ControllerInfo, Evaluation
from wheelgym.errors import ConfigError

REAL_ENVS = ["LineFollow-v0", "Snake-v0", "Gyrowheel-v0"]
SHORT = {"task.time_limit": 1.5}


def stepped_episodes(venv, episodes: int, seed: int, act) -> dict:
    """Each env's first ``episodes`` episodes of stepping ``venv`` with ``act()`` after
    ``reset(seed)``, from the episode infos: returns, lengths, end reasons, metrics."""
    n = venv.num_envs
    venv.reset(seed=seed)
    done = np.zeros(n, dtype=int)
    names = venv.unwrapped._metric_names if hasattr(venv, "unwrapped") else venv._metric_names
    out = {
        "r": np.zeros((n, episodes), np.float32),
        "l": np.zeros((n, episodes), np.int64),
        "end_reason": np.empty((n, episodes), object),
        **{m: np.zeros((n, episodes)) for m in names},
    }
    while (done < episodes).any():
        _, _, _, _, info = venv.step(act())
        if "episode" not in info:
            continue
        ep, mask = info["episode"], info["_episode"]
        for i in np.flatnonzero(mask & (done < episodes)):
            for k in out:
                out[k][i, done[i]] = ep[k][i]
            done[i] += 1
    return out


def assert_same(e: Evaluation, ref: dict) -> None:
    assert np.array_equal(e.returns.view(np.uint32), ref["r"].view(np.uint32))
    assert np.array_equal(e.lengths, ref["l"])
    assert (e.end_reasons == ref["end_reason"]).all()
    for name, v in e.metrics.items():
        assert np.array_equal(v.view(np.uint64), ref[name].view(np.uint64)), name
    assert e.env_steps == int(ref["l"].sum())


@pytest.mark.parametrize("env_id", REAL_ENVS)
def test_evaluate_equals_stepping_the_paper_controller_from_python(env_id):
    """``evaluate`` with per-env gains runs exactly the episodes of ``set_gains`` +
    ``baseline_actions`` stepped from Python (next_step autoresets, 2 threads), bit for bit;
    the envs' own gains are kept."""
    n = 140
    venv = wheelgym.make_vec(env_id, n, seed=0, overrides=SHORT, num_threads=2)
    info = venv.controller
    assert isinstance(info, ControllerInfo) and info.name in info.names()
    lo = np.array([g.search[0] for g in info.gains])
    hi = np.array([g.search[1] for g in info.gains])
    rng = np.random.default_rng(3)
    gains = np.clip(info.defaults + 0.1 * (hi - lo) * rng.standard_normal((n, len(lo))), lo, hi)
    got = venv.evaluate(info.name, gains, episodes=2, seed=7)
    assert np.array_equal(venv.gains(), np.tile(info.defaults, (n, 1))), "the envs' own gains are kept"
    assert got.returns.shape == (n, 2) and set(got.metrics) == set(venv.unwrapped._metric_names)
    venv.set_gains(gains)
    assert np.array_equal(venv.gains(), gains)
    ref = stepped_episodes(venv, 2, 7, venv.baseline_actions)
    assert_same(got, ref)
    # Different gains, different episodes: the gains are really used.
    default = venv.evaluate("baseline", info.defaults, episodes=2, seed=7)
    assert not np.array_equal(default.returns, got.returns)
    venv.close()


@pytest.mark.parametrize("env_id", REAL_ENVS)
def test_evaluate_equals_stepping_state_feedback_from_python(env_id):
    n = 9
    venv = wheelgym.make_vec(env_id, n, seed=0, overrides=SHORT)
    fb = venv.controller.feedback
    m, s = len(fb.input_names), len(fb.state_names)
    k = np.random.default_rng(1).normal(0.0, 0.3, (n, m, s))
    got = venv.evaluate("state_feedback", k, speed=0.4, seed=5)
    ref = stepped_episodes(venv, 1, 5, lambda: venv.controller_actions("state_feedback", k, speed=0.4))
    assert_same(got, ref)
    venv.close()


def test_lqr_from_the_linearization_follows_the_line():
    """A K from ``control.lqr`` on the straight-motion model (2.36) (the lateral and speed
    states): its linear closed loop is stable, python-control's poles are eig(A - B K), and in
    the simulator on the 1 m-radius oval the robot settles on the arcs at the offset the
    linear closed loop predicts for a constant curvature (the path frame's heading error
    grows at Ω - V κ, a type-0 loop without curvature feed-forward): within 10 % (the
    nonlinear path frame scales V κ by 1/(1 - κ y), about 2 % here). On the randomized
    scenario it never loses the line."""
    control = pytest.importorskip("control")
    states = ["y", "heading", "speed", "yaw_rate", "current_right", "current_left"]
    v = 0.8
    venv = wheelgym.make_vec("LineFollow-v0", 1, seed=0, overrides={"task.time_limit": 12.0, "start.lateral_offset": 0.0})
    lm = venv.linearize("straight", speed=v)[0].select(states)
    q = np.diag([400.0, 10.0, 10.0, 0.1, 0.0, 0.0])
    k, _, poles = control.lqr(lm.to_statespace(), q, 0.01 * np.eye(2))
    assert np.allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(lm.a - lm.b @ k)), rtol=1e-6)
    assert (np.real(poles) < 0).all()
    disturbance = np.zeros(len(states))
    disturbance[states.index("heading")] = -v / 1.0  # -V kappa on the arcs
    y_ss = -np.linalg.solve(lm.a - lm.b @ k, disturbance)[0]
    assert 0.005 < abs(y_ss) < 0.05, y_ss
    e = venv.evaluate("state_feedback", k, states=states, speed=v, seed=0)
    assert (e.end_reasons == "time_limit").all(), e.summary()
    assert e.metrics["max_abs_deviation"][0, 0] == pytest.approx(abs(y_ss), rel=0.10)
    assert e.metrics["distance"][0, 0] / 12.0 == pytest.approx(v, rel=0.05), "it cruises at the design speed"
    venv.close()

    venv = wheelgym.make_vec("LineFollow-v0", 32, seed=0, config="configs/line_follow_randomized.toml",
                             overrides={"task.time_limit": 8.0})
    e = venv.evaluate("state_feedback", k, states=states, speed=v, seed=0)
    assert (e.end_reasons == "time_limit").all() and (e.metrics["line_lost_steps"] == 0).all(), e.summary()
    venv.close()


def test_lqr_from_the_linearization_balances_the_gyrowheel():
    """A discrete LQR (``control.dlqr`` at the control period) on the upright model (5.2)
    keeps every randomized gyrowheel upright, its tilt within 0.1 rad."""
    control = pytest.importorskip("control")
    venv = wheelgym.make_vec("Gyrowheel-v0", 32, seed=0, config="configs/gyrowheel_randomized.toml",
                             overrides={"task.time_limit": 8.0})
    states = ["tilt", "platform_angle", "precession_angle", "heading_rate", "tilt_rate", "wheel_rate",
              "platform_rate", "precession_rate"]
    lm = venv.linearize("upright", speed=0.5)[0].select(states)
    q = np.diag([100.0, 10.0, 1.0, 0.0, 1.0, 1.0, 0.1, 0.01])
    r = np.diag([1 / 0.5**2, 1 / 24.0**2])
    k, _, poles = control.dlqr(lm.to_statespace(discrete=True), q, r)
    assert (np.abs(poles) <= 1.0 + 1e-9).all()
    e = venv.evaluate("state_feedback", k, states=states, seed=0)
    assert (e.end_reasons == "time_limit").all(), e.summary()
    assert e.metrics["max_tilt"].max() < 0.1
    # Without feedback on the tilt and beta the wheel falls: the gain really acts.
    k0 = k.copy()
    k0[:, [0, 2, 4, 7]] = 0.0
    e0 = venv.evaluate("state_feedback", k0, states=states, seed=0)
    assert (e0.end_reasons != "time_limit").mean() > 0.9, e0.summary()
    venv.close()


def test_bad_gains_and_controllers_are_clear_errors_and_lose_nothing():
    venv = wheelgym.make_vec("LineFollow-v0", 4, seed=0)
    venv.reset(seed=0)
    before = venv.gains().copy()
    with pytest.raises(ConfigError, match=r"gain \"gain\" of env 2 is NaN"):
        g = before.copy()
        g[2, 1] = np.nan
        venv.set_gains(g)
    with pytest.raises(ConfigError, match="expected shape \\(3,\\) or \\(4, 3\\)"):
        venv.set_gains([1.0, 2.0])
    with pytest.raises(ConfigError, match="no gain 'k9'"):
        venv.set_gains({"k9": 1.0})
    with pytest.raises(ConfigError, match="damping.*-1"):
        venv.set_gains({"damping": -1.0})
    with pytest.raises(ConfigError, match='unknown controller "pid"; this environment has "baseline"'):
        venv.evaluate("pid")
    with pytest.raises(ConfigError, match="needs its gains K"):
        venv.evaluate("state_feedback")
    with pytest.raises(ConfigError, match="expected K of shape \\(2, 7\\)"):
        venv.evaluate("state_feedback", np.zeros((2, 5)))
    with pytest.raises(ConfigError, match="unknown states \\['z'\\]"):
        venv.evaluate("state_feedback", np.zeros((2, 1)), states=["z"])
    with pytest.raises(ConfigError, match="non-finite"):
        venv.evaluate("state_feedback", np.full((2, 7), np.inf))
    with pytest.raises(ConfigError, match="episodes must be an integer >= 1"):
        venv.evaluate(episodes=0)
    with pytest.raises(ConfigError, match="episodes must be an integer >= 1"):
        venv.evaluate(episodes=2.5)
    with pytest.raises(ConfigError, match="seed must be an integer"):
        venv.evaluate(seed=-1)
    with pytest.raises(MemoryError, match="evaluate: the results of 4 envs"):
        venv.evaluate(episodes=10**12)
    with pytest.raises(ConfigError, match="use set_gains"):
        venv.controller_actions("baseline", [1.0, 2.0, 3.0])
    assert np.array_equal(venv.gains(), before)
    venv.set_gains({"gain": [100.0, 110.0, 120.0, 130.0]})
    assert venv.gains()[:, 1].tolist() == [100.0, 110.0, 120.0, 130.0]
    venv.step(venv.baseline_actions())
    venv.close()


def test_evaluate_ends_the_episodes_and_the_env_goes_on():
    venv = wheelgym.make_vec("Gyrowheel-v0", 3, seed=0, overrides=SHORT)
    venv.reset(seed=0)
    e = venv.evaluate(episodes=3, seed=1)
    assert e.returns.shape == (3, 3) and e.episodes == 3 and e.num_envs == 3
    assert e.env_steps_per_s > 0 and e.wall_time > 0
    s = e.summary()
    assert "ended_time_limit" in s and "time_upright" in s
    assert e.per_env("return").shape == (3,)
    # The next step starts new episodes (next_step autoreset), then stepping goes on.
    obs, rew, term, trunc, _ = venv.step(venv.baseline_actions())
    assert (rew == 0).all() and not term.any() and not trunc.any()
    venv.step(venv.baseline_actions())
    venv.close()


def test_sb3_and_torchrl_front_ends_evaluate_too():
    from wheelgym.sb3 import make_vec_env

    v = make_vec_env("LineFollow-v0", num_envs=2, seed=0, overrides=SHORT)
    assert v.evaluate(seed=0).returns.shape == (2, 1)
    v.close()
