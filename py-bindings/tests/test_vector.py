"""The gymnasium VectorEnv on the native batch: conformance, determinism, zero-copy, errors."""

from __future__ import annotations

import gc
import os
import tracemalloc

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import wheelgym
from wheelgym import ActionError, ConfigError, WheelgymError

SHORT = {"task.time_limit": 0.3}
RANDOMIZED = {
    "robot.platform_mass": {"uniform": [5.0, 9.0]},
    "ruler[0].noise_std": 0.002,
    "start.heading_error": {"uniform": [-0.3, 0.3]},
    "task.time_limit": 0.5,
}


def rollout(venv, steps: int, seed: int = 0):
    """Every output of `steps` steps of a state-dependent policy, copied."""
    obs, _ = venv.reset(seed=seed)
    out = [obs.copy()]
    for t in range(steps):
        a = np.clip(venv.baseline_actions() + 0.3 * np.sin(0.37 * (t + np.arange(venv.num_envs)))[:, None], -1, 1).astype(np.float32)
        obs, r, te, tr, info = venv.step(a)
        out += [obs.copy(), r.copy(), te.copy(), tr.copy()]
        if "final_obs" in info:
            out += [np.stack([o if o is not None else np.zeros_like(obs[0]) for o in info["final_obs"]])]
    return out


def same(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_spaces_and_metadata():
    venv = wheelgym.make_vec("LineFollow-v0", num_envs=8)
    assert venv.num_envs == 8
    assert venv.single_action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
    assert venv.single_observation_space.dtype == np.float32 and venv.single_observation_space.shape == (4,)
    assert venv.observation_space.shape == (8, 4) and venv.action_space.shape == (8, 2)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_names == ["ruler0_signal", "ruler0_detected", "wheel_speed_right", "wheel_speed_left"]
    for mode, enum in [("same_step", AutoresetMode.SAME_STEP), ("disabled", AutoresetMode.DISABLED)]:
        assert wheelgym.make_vec("LineFollow-v0", autoreset_mode=mode).metadata["autoreset_mode"] == enum
    assert wheelgym.make_vec("LineFollow-v0", autoreset_mode=AutoresetMode.SAME_STEP).metadata["autoreset_mode"] == AutoresetMode.SAME_STEP


def test_gymnasium_make_vec_uses_the_native_batch_with_arguments_passed_through(configs_dir):
    venv = gym.make_vec(
        "wheelgym/LineFollow-v0",
        num_envs=6,
        config=str(configs_dir / "line_follow.toml"),
        overrides={"robot.platform_mass": 9.0},
        seed=3,
        autoreset_mode="same_step",
        num_threads=2,
    )
    assert isinstance(venv, wheelgym.WheelgymVectorEnv)
    assert venv.num_envs == 6 and venv.num_threads in (1, 2)
    assert np.all(venv.params()["platform_mass"] == 9.0)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    direct = wheelgym.make_vec("LineFollow-v0", 6, overrides={"robot.platform_mass": 9.0}, seed=3, autoreset_mode="same_step")
    assert same(rollout(venv, 50, seed=4), rollout(direct, 50, seed=4))


def test_observations_inside_declared_bounds_and_flags_consistent():
    venv = wheelgym.make_vec("LineFollow-v0", 16, overrides=RANDOMIZED, autoreset_mode="same_step")
    obs, _ = venv.reset(seed=0)
    space = venv.observation_space
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(200):
        assert space.contains(obs)
        obs, r, te, tr, info = venv.step(rng.uniform(-1, 1, (16, 2)).astype(np.float32))
        assert r.dtype == np.float32 and te.dtype == np.bool_ and tr.dtype == np.bool_
        assert not np.any(te & tr)
        if te.any() or tr.any():
            ends += int((te | tr).sum())
            assert np.array_equal(info["_final_obs"], te | tr)
            for i in np.flatnonzero(te | tr):
                assert venv.single_observation_space.contains(info["final_obs"][i])
                assert info["final_info"]["episode"]["l"][i] > 0
    assert ends >= 16


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_same_seed_identical_arrays_across_thread_counts(mode):
    venvs = [wheelgym.make_vec("LineFollow-v0", 301, overrides=RANDOMIZED, autoreset_mode=mode, num_threads=t) for t in (1, 2)]
    assert [v.num_threads for v in venvs] == [1, 2], "the two-thread batch must use its pool"
    runs = [rollout(v, 120, seed=7) for v in venvs]
    assert same(runs[0], runs[1])
    other = rollout(wheelgym.make_vec("LineFollow-v0", 301, overrides=RANDOMIZED, autoreset_mode=mode), 120, seed=8)
    assert not same(runs[0], other)


def test_reset_seed_reproduces_and_none_continues():
    venv = wheelgym.make_vec("LineFollow-v0", 4, overrides=RANDOMIZED)
    a = rollout(venv, 60, seed=11)
    b = rollout(venv, 60, seed=11)
    assert same(a, b)
    venv.reset(seed=11)
    p1 = venv.params()["platform_mass"]
    venv.reset()
    p2 = venv.params()["platform_mass"]
    assert not np.array_equal(p1, p2), "an unseeded reset must continue the streams"


def test_single_env_equals_batch_env_zero():
    """gym.make's env and env 0 of a batch with the same seed give the same episode."""
    env = gym.make("wheelgym/LineFollow-v0", overrides=RANDOMIZED, seed=5)
    venv = wheelgym.make_vec("LineFollow-v0", 3, overrides=RANDOMIZED, seed=5, autoreset_mode="disabled")
    obs, _ = env.reset(seed=5)
    vobs, _ = venv.reset(seed=5)
    assert np.array_equal(obs, vobs[0])
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        obs, r, te, tr, info = env.step(a[0])
        vobs, vr, vte, vtr, vinfo = venv.step(a)
        assert np.array_equal(obs, vobs[0]) and r == vr[0] and te == vte[0] and tr == vtr[0]
        if te or tr:
            assert info["episode"]["r"] == pytest.approx(vinfo["episode"]["r"][0])
            break
    assert te or tr


def test_zero_copy_same_buffers_step_after_step():
    venv = wheelgym.make_vec("LineFollow-v0", 8)
    obs0, _ = venv.reset(seed=0)
    a = venv.baseline_actions()
    obs1, r1, te1, tr1, _ = venv.step(a)
    obs2, r2, te2, tr2, _ = venv.step(venv.baseline_actions())
    for x, y in [(obs0, obs1), (obs1, obs2), (r1, r2), (te1, te2), (tr1, tr2)]:
        assert np.shares_memory(x, y)
    assert np.shares_memory(obs2, venv.native.buffers()["obs"])
    assert not obs2.flags.writeable, "the in-place buffers are handed out read-only"
    # copy=True: fresh arrays every step, unchanged by the next.
    cvenv = wheelgym.make_vec("LineFollow-v0", 8, copy=True)
    cvenv.reset(seed=0)
    o1 = cvenv.step(cvenv.baseline_actions())[0]
    kept = o1.copy()
    o2 = cvenv.step(cvenv.baseline_actions())[0]
    assert not np.shares_memory(o1, o2) and np.array_equal(o1, kept)


def test_nothing_is_allocated_per_step_in_python():
    venv = wheelgym.make_vec("LineFollow-v0", 64)
    venv.reset(seed=0)
    a = np.zeros((64, 2), dtype=np.float32) + 0.2
    for _ in range(20):
        venv.step(a)
    gc.collect()
    tracemalloc.start()
    snap = tracemalloc.take_snapshot()
    for _ in range(500):
        venv.step(a)
    grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(snap, "filename") if s.size_diff > 0)
    tracemalloc.stop()
    # Only tracemalloc's own bookkeeping: far less than one observation array per step.
    assert grown < 64 * 4 * 4 * 10, grown


def test_state_and_params_readouts_are_named_and_si():
    venv = wheelgym.make_vec("LineFollow-v0", 5)
    venv.reset(seed=0)
    for _ in range(100):
        venv.step(venv.baseline_actions())
    s = venv.state()
    assert list(s) == ["x", "y", "heading", "wheel_angle_right", "wheel_angle_left", "speed", "yaw_rate", "current_right", "current_left"]
    assert all(v.shape == (5,) for v in s.values())
    assert np.all((s["speed"] > 0.8) & (s["speed"] < 1.2))
    p = venv.params()
    for k in ["platform_mass", "com_offset", "half_track", "wheel_radius", "gear_ratio", "motor_constant", "resistance", "inductance", "battery_voltage", "m", "J", "T_h", "tau", "nu"]:
        assert k in p
    assert p["m"][0] == pytest.approx(8.25403, rel=1e-5) and p["tau"][0] == pytest.approx(0.00523381, rel=1e-5)


def test_disabled_mode_and_reset_mask():
    venv = wheelgym.make_vec("LineFollow-v0", 3, overrides={"task.time_limit": 0.02}, autoreset_mode="disabled")
    venv.reset(seed=0)
    a = np.full((3, 2), 0.3, dtype=np.float32)
    venv.step(a)
    last, _, _, tr, _ = venv.step(a)
    assert tr.all()
    before = last.copy()
    with pytest.raises(WheelgymError, match="reset"):
        venv.step(a)
    obs, _ = venv.reset(options={"reset_mask": np.array([True, False, False])})
    assert np.array_equal(obs[1:], before[1:])
    with pytest.raises(WheelgymError, match="env 1"):
        venv.step(a)
    venv.reset(options={"reset_mask": np.array([False, True, True])})
    venv.step(a)
    with pytest.raises(ActionError, match="reset_mask"):
        venv.reset(options={"reset_mask": np.array([1, 0, 1])})


def test_bad_actions_raise_and_leave_the_state_unchanged():
    venv = wheelgym.make_vec("LineFollow-v0", 4)
    ref = wheelgym.make_vec("LineFollow-v0", 4)
    venv.reset(seed=2)
    ref.reset(seed=2)
    good = np.full((4, 2), 0.4, dtype=np.float32)
    venv.step(good)
    ref.step(good)
    bad_cases = [
        (np.zeros((4, 2)), "dtype float32, got float64"),
        (np.zeros((3, 2), np.float32), "shape"),
        (np.zeros((4,), np.float32), "shape"),
        ([[0.1, 0.2]] * 4, "float32"),
        ("left", "shape"),
    ]
    for bad, message in bad_cases:
        with pytest.raises(ActionError, match=message):
            venv.step(bad)
    for value, message in [(np.nan, "NaN"), (np.inf, "finite"), (1.01, r"\[-1, 1\]"), (-7.0, r"\[-1, 1\]")]:
        a = good.copy()
        a[2, 1] = value
        with pytest.raises(ActionError, match=message) as e:
            venv.step(a)
        assert "env 2" in str(e.value) and "voltage_left" in str(e.value)
        assert isinstance(e.value, ValueError)
    # Non-contiguous float32 arrays are fine.
    wide = np.full((4, 4), 0.4, dtype=np.float32)[:, ::2]
    o1 = venv.step(wide)[0].copy()
    o2 = ref.step(good)[0].copy()
    assert np.array_equal(o1, o2), "a refused step changed the state"
    assert np.array_equal(venv.state()["x"], ref.state()["x"])


def test_bad_configs_raise_config_error_with_the_dotted_key(configs_dir, tmp_path):
    cases = [
        ({"overrides": {"robot.platform_mass": -3.0}}, "robot.platform_mass"),
        ({"overrides": {"robot.platfrom_mass": 7.0}}, "did you mean `robot.platform_mass`"),
        ({"config": {"motor": {"gear_ratio": "x"}}}, "motor.gear_ratio"),
        ({"config": {"ruler": [{"cells": -1}]}}, r"ruler\[0\].cells"),
        ({"overrides": {"course.kind": "moon"}}, "course.kind"),
        ({"config": str(tmp_path / "missing.toml")}, "missing.toml"),
        ({"config": 42}, "config"),
        ({"autoreset_mode": "sometimes"}, "autoreset_mode"),
        ({"num_threads": 0}, "num_threads"),
        ({"backend": "cloud"}, "backend"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ConfigError, match=message):
            wheelgym.make_vec("LineFollow-v0", 2, **kwargs)
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nplatform_mass = 1")
    with pytest.raises(ConfigError, match="bad.toml"):
        wheelgym.make_vec("LineFollow-v0", config=str(bad))
    with pytest.raises(ConfigError, match="num_envs"):
        wheelgym.make_vec("LineFollow-v0", 0)
    with pytest.raises(ConfigError, match="unknown environment"):
        wheelgym.make_vec("Bicycle-v0")
    # A config file path and a dict of the same content give the same env.
    import tomllib

    as_dict = tomllib.loads((configs_dir / "slalom_turtle.toml").read_text())
    a = rollout(wheelgym.make_vec("LineFollow-v0", 2, config=as_dict), 30)
    b = rollout(wheelgym.make_vec("LineFollow-v0", 2, config=configs_dir / "slalom_turtle.toml"), 30)
    assert same(a, b)


def test_closed_env_raises_on_use():
    venv = wheelgym.make_vec("LineFollow-v0", 2)
    venv.reset()
    venv.close()
    venv.close()  # idempotent
    for call in [lambda: venv.reset(), lambda: venv.step(np.zeros((2, 2), np.float32)), venv.state, venv.params]:
        with pytest.raises(WheelgymError, match="closed"):
            call()
    env = gym.make("wheelgym/LineFollow-v0")
    env.reset()
    env.close()
    with pytest.raises(WheelgymError, match="closed"):
        env.step(np.zeros(2, np.float32))


def test_episode_infos_under_next_step():
    venv = wheelgym.make_vec("LineFollow-v0", 2, overrides={"task.time_limit": 0.05})
    venv.reset(seed=0)
    a = venv.baseline_actions()
    for _ in range(4):
        assert venv.step(a)[4] == {}
    obs, r, te, tr, info = venv.step(a)
    assert tr.all()
    ep = info["episode"]
    assert info["_episode"].all() and list(ep["end_reason"]) == ["time_limit", "time_limit"]
    assert np.all(ep["l"] == 5) and np.allclose(ep["t"], 0.05)
    assert "distance" in ep and "energy" in ep
    # The next step resets them: reward 0, no flags.
    obs, r, te, tr, info = venv.step(a)
    assert np.all(r == 0) and not te.any() and not tr.any()


def test_episode_infos_match_the_raw_outputs_where_episodes_end():
    """Under random actions episodes end at different steps: each info entry is the ended rows'
    raw output (the end reason's name, return, length, l * dt, final metrics) and 0 / None
    elsewhere, with the documented dtypes."""
    venv = wheelgym.make_vec("LineFollow-v0", 64, seed=3)
    venv.reset(seed=3)
    rng = np.random.default_rng(0)
    names = np.array(venv.native.end_reason_names, dtype=object)
    seen = 0
    for _ in range(400):
        *_, info = venv.step(rng.uniform(-1, 1, (64, 2)).astype(np.float32))
        if not info:
            continue
        out = venv.native.episode_outputs()
        ended = out["end_reason"] != 0
        ep = info["episode"]
        assert info["_episode"].dtype == np.bool_ and np.array_equal(info["_episode"], ended)
        assert ep["r"].dtype == np.float32 and np.array_equal(ep["r"], np.where(ended, out["episode_return"], 0).astype(np.float32))
        assert ep["l"].dtype == np.int64 and np.array_equal(ep["l"], np.where(ended, out["episode_length"], 0))
        assert np.array_equal(ep["t"], np.where(ended, out["episode_length"] * venv.native.control_period, 0.0))
        expect = np.full(64, None, dtype=object)
        expect[ended] = names[out["end_reason"][ended]]
        assert ep["end_reason"].dtype == object and list(ep["end_reason"]) == list(expect)
        for k, m in enumerate(venv.native.metric_names):
            assert np.array_equal(ep[m], np.where(ended, out["final_metrics"][:, k], 0.0)), m
        seen += int(ended.sum())
    assert seen > 20, seen


def _infos_equal(a: dict, b: dict) -> bool:
    """Two step infos with the same keys and equal entries (arrays, object arrays, dicts)."""
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, dict):
            if not _infos_equal(x, y):
                return False
        elif getattr(x, "dtype", None) == object:
            if len(x) != len(y) or any((u is None) != (v is None) or (u is not None and not np.array_equal(u, v)) for u, v in zip(x, y)):
                return False
        elif not (np.array_equal(x, y) and getattr(x, "dtype", None) == getattr(y, "dtype", None)):
            return False
    return True


@pytest.mark.parametrize("n", [16, 1000])
@pytest.mark.parametrize("mode", ["next_step", "same_step"])
@pytest.mark.parametrize("env_id", ["CartPole-v1", "LineFollow-v0"])
def test_the_one_call_step_equals_the_general_path(env_id, mode, n):
    """`step` takes one native call (`Batch.step_vector`) for the usual actions; the general
    path (checks and conversion in Python, then `Batch.step` and the infos) gives the same
    arrays and infos, bit for bit, episode ends included. At N = 1000 on two threads the
    batch steps in chunks, each filling its rows of the infos from its own thread (and 1000
    is no multiple of the step group). At N = 16 the one-call step copies the actions (an
    array of at most 1 KiB), at N = 1000 it borrows them for the step."""
    kw = {"autoreset_mode": mode, "num_threads": 2}
    if env_id == "LineFollow-v0":
        kw["overrides"] = {"task.time_limit": 0.3}
    fast, general = (wheelgym.make_vec(env_id, n, seed=5, **kw) for _ in range(2))
    general._step_vector = lambda actions: None  # every step through the general path
    for v in (fast, general):
        v.reset(seed=5)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(120):
        if env_id == "CartPole-v1":
            a = rng.integers(0, 2, size=n, dtype=np.int64)
        else:
            a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        assert fast.native.step_vector is not None
        f, g = fast.step(a), general.step(a)
        for x, y in zip(f[:4], g[:4]):
            assert np.array_equal(x, y) and x.dtype == y.dtype
        assert _infos_equal(f[4], g[4]), (f[4], g[4])
        ended += bool(f[4])
    assert ended > 3, ended


def _deep_copy_infos(info: dict) -> dict:
    return {k: _deep_copy_infos(v) if isinstance(v, dict) else v.copy() for k, v in info.items()}


@pytest.mark.parametrize("n", [64, 1000])
@pytest.mark.parametrize("backend", ["inprocess", "server"])
def test_infos_a_caller_keeps_never_change(backend, n):
    """`step` fills the arrays of an earlier step's infos again once nobody holds them; infos
    (or one array, or a view of one) that a caller keeps are never reused: after 200 more
    steps they still hold their own step's values. Those that nobody kept are refilled with the
    values fresh arrays would have (the one-call step against the general path, above). At
    N = 1000 in-process the stepping threads fill them, at N = 64 the calling thread."""
    from wheelgym.server import LocalServer

    server = LocalServer(name=f"pytest-keep-{os.getpid()}", threads=2) if backend == "server" else None
    kw = {"backend": "server", "server": server.name} if server else {"num_threads": 2}
    venv = wheelgym.make_vec("CartPole-v1", n, seed=3, **kw)
    venv.reset(seed=3)
    rng = np.random.default_rng(4)
    kept, arrays, views = [], [], []
    for t in range(400):
        info = venv.step(rng.integers(0, 2, size=n, dtype=np.int64))[4]
        if not info:
            continue
        if t % 7 == 0:
            kept.append((info, _deep_copy_infos(info)))
        elif t % 7 == 1:
            arrays.append((info["episode"]["end_reason"], info["episode"]["end_reason"].copy()))
        elif t % 7 == 2:
            view = info["episode"]["r"][10:40]
            views.append((view, view.copy()))
    assert len(kept) > 10 and len(arrays) > 10 and len(views) > 10
    for info, copy in kept:
        assert _infos_equal(info, copy)
    for a, copy in arrays:
        assert list(a) == list(copy)
    for v, copy in views:
        assert np.array_equal(v, copy)
    venv.close()
    if server:
        server.stop()


@pytest.mark.parametrize("n", [64, 1000])
def test_end_reason_names_are_counted_exactly(n):
    """The end-reason arrays are rewritten with one net reference-count change per name: after
    hundreds of steps (ended rows named, then set to None again, at N = 64 by the calling
    thread, at N = 1000 from the stepping threads' lists), closing the env leaves a name
    with exactly the references the test holds, neither leaked nor released early."""
    import sys

    venv = wheelgym.make_vec("CartPole-v1", n, seed=5, num_threads=2)
    venv.reset(seed=5)
    rng = np.random.default_rng(6)
    name = None
    for _ in range(300):
        info = venv.step(rng.integers(0, 2, size=n, dtype=np.int64))[4]
        if info:
            why = info["episode"]["end_reason"]
            ended = info["_episode"]
            assert all(w is None for w in why[~ended]) and all(isinstance(w, str) for w in why[ended])
            name = why[ended][0]
    assert name is not None
    del info, why
    venv.close()
    del venv
    gc.collect()
    assert sys.getrefcount(name) == 2, "the test's reference and getrefcount's argument"


def test_the_one_call_step_refuses_bad_choices_and_passes_other_actions_on():
    """A choice out of range is an ActionError naming the env, with nothing stepped; actions
    that are not the usual int64 [N] (int32, [N, 1], lists) take the general path."""
    venv = wheelgym.make_vec("CartPole-v1", 4, seed=2)
    ref = wheelgym.make_vec("CartPole-v1", 4, seed=2)
    venv.reset(seed=2)
    ref.reset(seed=2)
    before = venv.native.state().copy()
    with pytest.raises(ActionError, match=r"action for env 2: expected an integer in \[0, 1\] \(Discrete\(2\)\), got 5"):
        venv.step(np.array([0, 1, 5, 0], dtype=np.int64))
    with pytest.raises(ActionError, match="env 0"):
        venv.step(np.array([-1, 1, 1, 0], dtype=np.int64))
    assert np.array_equal(venv.native.state(), before)
    assert venv.native.step_vector(np.array([0, 1, 1, 0], dtype=np.int32)) is None
    assert venv.native.step_vector(np.zeros((4, 1), dtype=np.int64)) is None
    assert np.array_equal(venv.native.state(), before)
    for a in (np.array([1, 0, 1, 1], dtype=np.int32), np.array([[1], [0], [1], [1]]), [1, 0, 1, 1], np.array([1, 0, 1, 1])):
        assert np.array_equal(venv.step(a)[0], ref.step(np.array([1, 0, 1, 1]))[0])


@pytest.mark.parametrize("env_id", ["CartPole-v1", "LineFollow-v0"])
def test_small_action_arrays_are_copied_for_the_step(env_id):
    """Action arrays of at most 1 KiB are copied into the batch's own buffer before the step
    (numpy's borrow bookkeeping cost more than the copy, a tenth of a step at N = 1): a
    read-only array, a caller reusing one array step after step, and a fresh array each step
    step alike, bit for bit, through the one-call path."""
    n = 8
    a, b = (wheelgym.make_vec(env_id, n, seed=4) for _ in range(2))
    for v in (a, b):
        v.reset(seed=4)
    rng = np.random.default_rng(3)
    reused = np.zeros(n, dtype=np.int64) if env_id == "CartPole-v1" else np.zeros((n, 2), dtype=np.float32)
    for t in range(60):
        fresh = rng.integers(0, 2, size=n, dtype=np.int64) if env_id == "CartPole-v1" else rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        reused[...] = fresh
        frozen = fresh.copy()
        frozen.flags.writeable = False
        arr = frozen if t % 2 else reused
        assert a.native.step_vector(arr) is not None
        x = a.native.state().copy()
        assert b.native.step_vector(fresh) is not None
        assert np.array_equal(x, b.native.state()), t
        reused[...] = 0  # writing into the array after the step changes nothing stepped


def test_copy_can_be_switched_after_construction():
    venv = wheelgym.make_vec("LineFollow-v0", 2)
    venv.reset(seed=0)
    a = np.zeros((2, 2), dtype=np.float32)
    o1 = venv.step(a)[0]
    assert np.shares_memory(o1, venv.step(a)[0])
    venv.copy = True
    o2 = venv.step(a)[0]
    assert o2.flags.writeable and not np.shares_memory(o2, venv.step(a)[0])
    venv.copy = False
    assert np.shares_memory(o1, venv.step(a)[0])


def test_render_single_and_tiled():
    venv = wheelgym.make_vec("LineFollow-v0", 4, render_mode="rgb_array", render_envs=[0, 1, 2, 3], render_size=64)
    venv.reset(seed=0)
    img = venv.render()
    assert img.dtype == np.uint8 and img.shape == (128, 128, 3)
    env = gym.make("wheelgym/LineFollow-v0", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.std() > 5
    assert wheelgym.make_vec("LineFollow-v0").render() is None


def test_config_reference_and_ids():
    assert wheelgym.env_ids()[0] == "LineFollow-v0"
    ref = wheelgym.config_reference("LineFollow-v0")
    assert "robot.platform_mass" in ref and "| kg |" in ref
