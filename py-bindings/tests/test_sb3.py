"""The stable-baselines3 adapter: DummyVecEnv conformance, copies, seeding, attributes, errors,
SB3's wrappers and algorithms, and a short PPO run that learns (marked slow)."""

from __future__ import annotations

import time
import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch  # noqa: E402  (after the skip: torch comes with SB3)
from stable_baselines3 import PPO, TD3  # noqa: E402
from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.noise import NormalActionNoise  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize  # noqa: E402

import wheelgym  # noqa: E402
from wheelgym import ActionError, ConfigError, WheelgymError  # noqa: E402
from wheelgym.sb3 import WheelgymSB3VecEnv, make_vec_env  # noqa: E402

# Short randomized episodes (0.5 s): start heading, mass and ruler noise drawn per reset.
RANDOMIZED = {
    "robot.platform_mass": {"uniform": [5.0, 9.0]},
    "ruler[0].noise_std": 0.002,
    "start.heading_error": {"uniform": [-0.3, 0.3]},
    "task.time_limit": 0.5,
}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """Small MLPs on a 2-core machine: one torch thread is the fastest and deterministic."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def policy(obs_baseline: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
    """Baseline plus noise, with bursts of hard turning that lose the line (terminations)."""
    a = obs_baseline + 0.2 * rng.standard_normal(obs_baseline.shape)
    if (t // 37) % 4 == 3:
        a[:, 0] += 0.9
        a[:, 1] -= 0.9
    return np.clip(a, -1, 1).astype(np.float32)


def assert_step_equal(ours, theirs, rows=slice(None)) -> None:
    """ours/theirs: (obs, rewards, dones, infos); compares ours[rows] with all of theirs."""
    (o1, r1, d1, i1), (o2, r2, d2, i2) = ours, theirs
    assert o1.dtype == o2.dtype == np.float32 and r1.dtype == r2.dtype == np.float32 and d1.dtype == d2.dtype == np.bool_
    np.testing.assert_array_equal(o1[rows], o2)
    np.testing.assert_array_equal(r1[rows], r2)
    np.testing.assert_array_equal(d1[rows], d2)
    for a, b in zip(np.array(i1, dtype=object)[rows], i2):
        assert a.keys() == b.keys()
        assert type(a["TimeLimit.truncated"]) is type(b["TimeLimit.truncated"]) is bool
        assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
        if "terminal_observation" in b:
            assert a["terminal_observation"].dtype == b["terminal_observation"].dtype
            np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
            assert a["end_reason"] == b["end_reason"]
            assert a["episode"] == b["episode"]


# ---------------------------------------------------------------------------- conformance
def test_is_an_sb3_vec_env_with_the_single_env_spaces():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        venv = make_vec_env("LineFollow-v0", num_envs=4)
    assert isinstance(venv, VecEnv) and isinstance(venv, WheelgymSB3VecEnv)
    single = wheelgym.make("LineFollow-v0")
    assert venv.num_envs == 4
    assert venv.observation_space == single.observation_space
    assert venv.action_space == single.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
    assert venv.render_mode is None and venv.metadata == single.metadata
    assert venv.native.autoreset_mode == "same_step"
    assert venv.observation_names == ["ruler0_signal", "ruler0_detected", "wheel_speed_right", "wheel_speed_left"]
    assert venv.action_names == ["voltage_right", "voltage_left"]
    assert venv.max_episode_steps == 3000 and venv.control_period == pytest.approx(0.01)
    assert make_vec_env("wheelgym/LineFollow-v0").env_id == "LineFollow-v0"
    obs = venv.reset()
    assert obs.shape == (4, 4) and obs.dtype == np.float32


@pytest.mark.parametrize("seed", [0, 7])
def test_matches_dummy_vec_env_step_for_step(seed):
    """N = 1 against DummyVecEnv over wheelgym.make with the same seed, over many short
    episodes ending both ways: obs, rewards, dones, infos (terminal_observation,
    TimeLimit.truncated, end_reason, episode) identical."""
    ours = make_vec_env("LineFollow-v0", 1, overrides=RANDOMIZED, seed=seed)
    theirs = DummyVecEnv([lambda: wheelgym.make("LineFollow-v0", overrides=RANDOMIZED, seed=seed)])
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    rng = np.random.default_rng(seed)
    reasons = []
    for t in range(600):
        a = policy(ours.baseline_actions(), t, rng)
        np.testing.assert_array_equal(ours.baseline_actions(), np.stack(theirs.env_method("baseline_action")))
        r_ours, r_theirs = ours.step(a), theirs.step(a.copy())
        assert_step_equal(r_ours, r_theirs)
        if r_ours[2][0]:
            reasons.append((r_ours[3][0]["end_reason"], r_ours[3][0]["TimeLimit.truncated"]))
    assert ("time_limit", True) in reasons and ("line_lost", False) in reasons, reasons
    assert len(reasons) >= 12
    # The per-env read-outs agree too.
    assert ours.env_method("state") == theirs.env_method("state")
    assert ours.env_method("params") == theirs.env_method("params")
    np.testing.assert_array_equal(ours.env_method("baseline_action")[0], theirs.env_method("baseline_action")[0])
    for name in ("render_mode", "observation_space", "action_space", "metadata"):
        assert ours.get_attr(name) == theirs.get_attr(name), name
    assert ours.env_is_wrapped(Monitor) == theirs.env_is_wrapped(Monitor) == [False]


def test_env_zero_of_a_batch_matches_dummy_vec_env_after_seed(configs_dir):
    """A batch of 3 seeded with venv.seed(s) (as SB3's algorithms do): env 0 is a single env
    seeded s. With the randomized config (a random course per env)."""
    cfg = configs_dir / "line_follow_randomized.toml"
    over = {"task.time_limit": 0.4}
    ours = make_vec_env("LineFollow-v0", 3, config=cfg, overrides=over, seed=99)
    theirs = DummyVecEnv([lambda: wheelgym.make("LineFollow-v0", config=cfg, overrides=over, seed=1234)])
    assert ours.seed(11) == [11, 12, 13]
    theirs.seed(11)
    np.testing.assert_array_equal(ours.reset()[:1], theirs.reset())
    rng = np.random.default_rng(1)
    ends = 0
    for t in range(300):
        a = policy(ours.baseline_actions(), t, rng)
        r_ours, r_theirs = ours.step(a), theirs.step(a[:1].copy())
        assert_step_equal(r_ours, r_theirs, rows=slice(0, 1))
        ends += int(r_ours[2][0])
    assert ends >= 5
    # The seed applies once: a later reset continues the streams.
    assert ours._seeds == [None] * 3
    np.testing.assert_array_equal(ours.reset()[:1], theirs.reset())


def test_infos_are_fresh_dicts_with_sb3_keys():
    venv = make_vec_env("LineFollow-v0", 4, overrides={"task.time_limit": 0.05})
    venv.reset()
    a = np.zeros((4, 2), np.float32)
    for t in range(4):
        obs, rew, dones, infos = venv.step(a)
        assert len(infos) == 4 and len({id(i) for i in infos}) == 4
        for info in infos:
            assert info == {"TimeLimit.truncated": False}
    obs, rew, dones, infos = venv.step(a)
    assert dones.all()
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True and info["end_reason"] == "time_limit"
        assert info["episode"]["l"] == 5 and info["episode"]["t"] == pytest.approx(0.05)
        assert set(venv.native.metric_names) <= set(info["episode"])
        assert info["terminal_observation"].shape == (4,)
    # The returned obs are the next episode's first observations.
    np.testing.assert_array_equal(obs, make_vec_env("LineFollow-v0", 4).reset())


# ---------------------------------------------------------------------------- copies
def test_returned_arrays_are_copies_unchanged_by_later_steps():
    venv = make_vec_env("LineFollow-v0", 3, overrides=RANDOMIZED, seed=2)
    buf = venv.native.buffers()["obs"]
    first = venv.reset()
    kept = [(first, first.copy())]
    rng = np.random.default_rng(0)
    terminal = []
    for t in range(120):
        obs, rew, dones, infos = venv.step(policy(venv.baseline_actions(), t, rng))
        assert not np.shares_memory(obs, buf)
        kept += [(obs, obs.copy()), (rew, rew.copy()), (dones, dones.copy())]
        terminal += [(i["terminal_observation"], i["terminal_observation"].copy()) for i in infos if "terminal_observation" in i]
    assert len(terminal) >= 3
    assert not np.array_equal(kept[0][0], kept[-3][0])  # the observations did change
    for stored, snapshot in kept + terminal:
        np.testing.assert_array_equal(stored, snapshot)


def test_the_observation_of_one_step_is_unchanged_after_the_next():
    venv = make_vec_env("LineFollow-v0", 2)
    venv.reset()
    a = np.full((2, 2), 0.6, np.float32)
    obs1, *_ = venv.step(a)
    snapshot = obs1.copy()
    obs2, *_ = venv.step(a)
    assert not np.array_equal(obs2, snapshot)
    np.testing.assert_array_equal(obs1, snapshot)


# ---------------------------------------------------------------------------- actions
def test_float64_and_non_contiguous_actions_are_converted():
    twins = [make_vec_env("LineFollow-v0", 3, overrides=RANDOMIZED, seed=5) for _ in range(2)]
    for v in twins:
        v.reset()
    rng = np.random.default_rng(3)
    for t in range(60):
        a32 = policy(twins[0].baseline_actions(), t, rng)
        a64 = np.asfortranarray(a32.astype(np.float64))
        variants = [a64, a64.T.copy().T, np.repeat(a32, 2, axis=1)[:, ::2], a32.tolist()]
        out_ref = twins[0].step(a32)
        out = twins[1].step(variants[t % len(variants)])
        assert_step_equal(out, out_ref)


@pytest.mark.parametrize(
    "bad",
    [
        np.array([[np.nan, 0.0]] * 2),
        np.array([[0.0, np.inf]] * 2, np.float32),
        np.array([[1.5, 0.0], [0.0, 0.0]], np.float32),
        np.zeros((2, 3), np.float32),
        np.zeros((3, 2), np.float32),
        np.zeros(4, np.float32),
        np.array([["a", "b"], ["c", "d"]]),
        "not an array",
    ],
    ids=["nan64", "inf", "out_of_range", "wide", "tall", "flat", "strings", "str"],
)
def test_bad_actions_raise_action_error_and_step_nothing(bad):
    venv, twin = make_vec_env("LineFollow-v0", 2, seed=3), make_vec_env("LineFollow-v0", 2, seed=3)
    venv.reset(), twin.reset()
    good = np.full((2, 2), 0.4, np.float32)
    venv.step(good), twin.step(good)
    with pytest.raises(ActionError):
        venv.step(bad)
    assert_step_equal(venv.step(good), twin.step(good))


def test_step_wait_without_step_async_raises():
    venv = make_vec_env("LineFollow-v0", 2)
    venv.reset()
    with pytest.raises(WheelgymError, match="step_async"):
        venv.step_wait()
    venv.step_async(np.zeros((2, 2)))
    venv.step_wait()
    with pytest.raises(WheelgymError, match="step_async"):
        venv.step_wait()


# ---------------------------------------------------------------------------- seeding
def test_seed_applies_at_the_next_reset_only():
    overrides = {k: v for k, v in RANDOMIZED.items() if k != "task.time_limit"}
    venv = make_vec_env("LineFollow-v0", 4, overrides=overrides, seed=0)
    fresh = make_vec_env("LineFollow-v0", 4, overrides=overrides, seed=21).reset()
    assert venv.seed(21) == [21, 22, 23, 24]
    np.testing.assert_array_equal(venv.reset(), fresh)
    assert not np.array_equal(venv.reset(), fresh)  # the seed was used once
    assert len(venv.seed()) == 4 and venv._seeds[0] is not None  # seed(None) draws one
    venv.reset()


def test_sb3_algorithms_seed_the_batch():
    venv = make_vec_env("LineFollow-v0", 3)
    PPO("MlpPolicy", venv, n_steps=8, batch_size=24, seed=5, device="cpu")
    assert venv._seeds == [5, 6, 7]


def test_seeds_and_options_wheelgym_cannot_honour_are_refused():
    venv = make_vec_env("LineFollow-v0", 3)
    venv._seeds = [1, 5, None]
    with pytest.raises(ConfigError, match="seed"):
        venv.reset()
    venv._seeds = [-1, 0, 1]
    with pytest.raises(ConfigError, match="seed"):
        venv.reset()
    venv._seeds = [None] * 3
    venv.set_options({"reset_mask": [True, False, True]})
    with pytest.raises(ConfigError, match="options"):
        venv.reset()
    venv.set_options(None)
    venv.reset()


# ---------------------------------------------------------------------------- attributes
def test_get_attr_set_attr_with_indices():
    venv = make_vec_env("LineFollow-v0", 3, overrides={"task.time_limit": 2.0})
    assert venv.get_attr("render_mode") == [None] * 3
    assert venv.get_attr("render_mode", indices=1) == [None]
    assert venv.get_attr("observation_space", [0, 2]) == [venv.observation_space] * 2
    assert venv.get_attr("max_episode_steps", -1) == [200]
    assert venv.get_attr("control_period", np.int64(0)) == [pytest.approx(0.01)]
    assert venv.get_attr("env_id") == ["LineFollow-v0"] * 3
    with pytest.raises(IndexError):
        venv.get_attr("render_mode", 3)
    with pytest.raises(AttributeError):
        venv.get_attr("no_such_attribute")
    assert venv.has_attr("action_space") and not venv.has_attr("no_such_attribute")

    spec = venv.get_attr("spec", 0)[0]
    assert spec.id == "wheelgym/LineFollow-v0"
    rebuilt = gym.make(spec)
    assert rebuilt.unwrapped.native.max_episode_steps == 200

    # Unknown attributes are stored per env, as DummyVecEnv's setattr would.
    venv.set_attr("difficulty", 0.5, indices=[1, 2])
    assert venv.get_attr("difficulty", [1, 2]) == [0.5, 0.5]
    with pytest.raises(AttributeError):
        venv.get_attr("difficulty")  # env 0 has none
    venv.set_attr("difficulty", 1.0)
    assert venv.get_attr("difficulty") == [1.0, 1.0, 1.0]
    # What the config determines is read-only.
    for name in ("observation_space", "action_space", "max_episode_steps", "spec"):
        with pytest.raises(AttributeError, match="config"):
            venv.set_attr(name, None)
    venv.set_attr("render_mode", "rgb_array", indices=0)
    assert venv.get_attr("render_mode") == ["rgb_array", None, None]
    with pytest.raises(ConfigError):
        venv.set_attr("render_mode", "human")


def test_env_method_reads_out_each_env():
    venv = make_vec_env("LineFollow-v0", 3, overrides=RANDOMIZED, seed=4)
    venv.reset()
    for _ in range(10):
        venv.step(venv.baseline_actions())
    state, params = venv.state(), venv.params()
    states = venv.env_method("state")
    assert len(states) == 3 and list(states[0]) == venv.native.state_names
    for i, s in enumerate(states):
        assert all(isinstance(v, float) for v in s.values())
        assert s == {k: state[k][i] for k in state}
    assert venv.env_method("state", indices=[2]) == [states[2]]
    assert venv.env_method("params", indices=1)[0] == {k: params[k][1] for k in params}
    assert venv.env_method("params", indices=1)[0]["platform_mass"] != venv.env_method("params", indices=2)[0]["platform_mass"]
    baseline = venv.env_method("baseline_action", indices=[0, 2])
    np.testing.assert_array_equal(np.stack(baseline), venv.baseline_actions()[[0, 2]])
    assert baseline[0].dtype == np.float32 and baseline[0].shape == (2,)
    assert set(venv.env_method("metrics")[0]) == set(venv.native.metric_names)
    assert venv.env_method("get_wrapper_attr", "render_mode") == [None] * 3
    course = venv.env_method("scene", indices=0)[0]["panels"][0]["shapes"][0]
    assert course["kind"] == "polyline" and len(course["points"]) == 400
    venv.set_attr("double", lambda x: 2 * x, indices=0)
    assert venv.env_method("double", 21, indices=0) == [42]
    with pytest.raises(AttributeError):
        venv.env_method("no_such_method")
    with pytest.raises(TypeError):
        venv.env_method("state", 1)
    assert venv.env_is_wrapped(Monitor) == [False] * 3
    assert venv.env_is_wrapped(gym.Wrapper, indices=[1]) == [False]


# ---------------------------------------------------------------------------- render, close, errors
def test_render_and_get_images():
    venv = make_vec_env("LineFollow-v0", 3, render_mode="rgb_array", render_size=64)
    venv.reset()
    assert venv.render_mode == "rgb_array"
    images = venv.get_images()
    assert len(images) == 3 and all(im.shape == (64, 64, 3) and im.dtype == np.uint8 for im in images)
    tiled = venv.render()
    assert tiled.shape == (128, 128, 3)
    np.testing.assert_array_equal(venv.render("rgb_array"), tiled)
    venv.set_attr("render_mode", None, indices=1)
    assert venv.get_images()[1] is None
    venv.set_attr("render_size", 32, indices=0)
    assert venv.get_images()[0].shape == (32, 32, 3) and venv.env_method("render", indices=0)[0].shape == (32, 32, 3)

    plain = make_vec_env("LineFollow-v0", 2)
    with pytest.warns(UserWarning):
        assert plain.render() is None
    with pytest.warns(UserWarning):
        assert plain.get_images() == [None, None]


def test_close_is_idempotent_and_later_use_raises():
    venv = make_vec_env("LineFollow-v0", 2)
    venv.reset()
    venv.close()
    venv.close()
    assert venv.closed
    with pytest.raises(WheelgymError, match="closed"):
        venv.reset()
    with pytest.raises(WheelgymError, match="closed"):
        venv.step(np.zeros((2, 2), np.float32))
    with pytest.raises(WheelgymError, match="closed"):
        venv.env_method("state")


def test_bad_arguments_raise_config_error_as_the_gymnasium_wrapper_does():
    for kwargs in [
        {"backend": "server", "num_threads": 2},
        {"backend": "grpc"},
        {"server": "wheelgym-0"},
        {"num_envs": 0},
        {"num_envs": 2.0},
        {"render_mode": "human"},
        {"seed": -1},
        {"overrides": {"robot.platform_mass": -3.0}},
        {"overrides": {"robot.no_such_key": 1.0}},
    ]:
        with pytest.raises(ConfigError) as ours:
            make_vec_env("LineFollow-v0", **{"num_envs": 2, **kwargs})
        if "seed" not in kwargs:
            with pytest.raises(ConfigError) as theirs:
                wheelgym.make_vec("LineFollow-v0", **{"num_envs": 2, **kwargs})
            assert str(ours.value) == str(theirs.value), kwargs
    with pytest.raises(ConfigError):
        make_vec_env("NoSuchEnv-v0")


# ---------------------------------------------------------------------------- SB3's tools
def test_check_env_passes_on_the_single_env_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(wheelgym.make("LineFollow-v0"), warn=True)
        check_env(wheelgym.make("LineFollow-v0", overrides=RANDOMIZED, seed=3), warn=True)


def test_vec_monitor_episode_stats_match_ours():
    monitored = VecMonitor(make_vec_env("LineFollow-v0", 4, overrides=RANDOMIZED, seed=8))
    raw = make_vec_env("LineFollow-v0", 4, overrides=RANDOMIZED, seed=8)
    monitored.reset(), raw.reset()
    rng = np.random.default_rng(2)
    sums, episodes = np.zeros(4), 0
    for t in range(300):
        a = policy(raw.baseline_actions(), t, rng)
        _, r_mon, d_mon, i_mon = monitored.step(a)
        _, r_raw, d_raw, i_raw = raw.step(a)
        np.testing.assert_array_equal(r_mon, r_raw)
        np.testing.assert_array_equal(d_mon, d_raw)
        sums += r_raw
        for k in np.flatnonzero(d_raw):
            ours, theirs = i_raw[k]["episode"], i_mon[k]["episode"]
            assert theirs["l"] == ours["l"]
            assert theirs["r"] == pytest.approx(ours["r"], rel=1e-5, abs=1e-6)
            assert theirs["r"] == pytest.approx(sums[k], rel=1e-5, abs=1e-6)
            assert i_mon[k]["end_reason"] == i_raw[k]["end_reason"]
            sums[k] = 0.0
            episodes += 1
    assert episodes >= 20


def test_vec_normalize_runs_and_normalizes_terminal_observations(tmp_path):
    inner = make_vec_env("LineFollow-v0", 4, overrides=RANDOMIZED, seed=1)
    venv = VecNormalize(inner, gamma=0.99)
    obs = venv.reset()
    rng = np.random.default_rng(0)
    terminal = 0
    for t in range(300):
        obs, rew, dones, infos = venv.step(policy(venv.baseline_actions(), t, rng))
        assert obs.dtype == np.float32 and np.all(np.abs(obs) <= venv.clip_obs)
        for k in np.flatnonzero(dones):
            raw_final = infos[k]["terminal_observation"]
            assert raw_final.shape == (4,) and np.all(np.abs(raw_final) <= venv.clip_obs)
            terminal += 1
    assert terminal >= 10
    assert venv.obs_rms.count > 1000 and np.all(venv.obs_rms.var > 0)
    # Attribute access and env_method go through to the batch.
    assert set(venv.state()) >= {"x", "y", "heading"} and len(venv.env_method("state")) == 4
    venv.save(str(tmp_path / "vn.pkl"))
    loaded = VecNormalize.load(str(tmp_path / "vn.pkl"), make_vec_env("LineFollow-v0", 4, overrides=RANDOMIZED, seed=1))
    np.testing.assert_allclose(loaded.obs_rms.mean, venv.obs_rms.mean)


def test_sb3_algorithms_run_on_it():
    """PPO (float32 actions) and TD3 (float64 actions from its noise) learn a few steps under
    VecMonitor + VecNormalize; evaluate_policy reads VecMonitor's episodes."""
    venv = VecNormalize(VecMonitor(make_vec_env("LineFollow-v0", 4, overrides={"task.time_limit": 0.3})))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256 and len(model.ep_info_buffer) > 0
    eval_env = VecMonitor(make_vec_env("LineFollow-v0", 2, overrides={"task.time_limit": 0.3}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mean, std = evaluate_policy(model, eval_env, n_eval_episodes=4)
    assert np.isfinite(mean)

    td3 = TD3(
        "MlpPolicy",
        make_vec_env("LineFollow-v0", 2, overrides={"task.time_limit": 0.3}),
        learning_starts=64,
        train_freq=16,
        gradient_steps=1,
        batch_size=32,
        action_noise=NormalActionNoise(np.zeros(2), 0.3 * np.ones(2)),
        seed=0,
        device="cpu",
    )
    td3.learn(128)
    assert td3.num_timesteps == 128


# ---------------------------------------------------------------------------- learning
def mean_first_episode_return(venv, act) -> float:
    """Mean over envs of the first episode's return under ``act(obs)``."""
    obs = venv.reset()
    returns = np.full(venv.num_envs, np.nan)
    while np.isnan(returns).any():
        obs, _, dones, infos = venv.step(act(obs))
        for k in np.flatnonzero(dones):
            if np.isnan(returns[k]):
                returns[k] = infos[k]["episode"]["r"]
    return float(returns.mean())


@pytest.mark.slow
def test_ppo_learns_to_beat_a_random_policy_clearly():
    """60k steps of PPO on 8 envs of 5 s episodes: the deterministic policy follows the line
    through the first curve (return > 4; driving straight earns ~3.2 and loses the line at the
    curve, a random policy loses it within ~1 s with a return ~ -0.2). About 10 s here; with
    seed 0 it reaches 6.1 (seeds 1-3: 6.9, 7.4, 6.9)."""
    over = {"task.time_limit": 5.0}
    t0 = time.perf_counter()
    venv = VecNormalize(make_vec_env("LineFollow-v0", 8, overrides=over, seed=0), gamma=0.995)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=256,
        batch_size=512,
        n_epochs=10,
        gamma=0.995,
        learning_rate=3e-4,
        policy_kwargs=dict(net_arch=[64, 64], log_std_init=-1.0),
        seed=0,
        device="cpu",
    )
    model.learn(60_000)
    train_time = time.perf_counter() - t0

    eval_env = VecNormalize(make_vec_env("LineFollow-v0", 8, overrides=over, seed=1000), training=False, norm_reward=False)
    eval_env.obs_rms = venv.obs_rms.copy()
    trained = mean_first_episode_return(eval_env, lambda obs: model.predict(obs, deterministic=True)[0])
    rng = np.random.default_rng(0)
    rand_env = make_vec_env("LineFollow-v0", 8, overrides=over, seed=1000)
    random_return = mean_first_episode_return(rand_env, lambda obs: rng.uniform(-1, 1, (8, 2)))
    print(f"PPO 60k steps in {train_time:.1f} s: mean return {trained:.3f}, random policy {random_return:.3f}")
    assert random_return < 0.5
    assert trained > 4.0 and trained > random_return + 4.0


@pytest.mark.slow
def test_ppo_drives_the_snake_to_the_finish_in_navigation_mode():
    """Snake-v0 in the ``navigation`` mode (the on-board computer's virtual ruler on the path it
    planned through the beacons it mapped, and the wheel speeds): 100k steps of PPO on 16 envs
    and the deterministic policy passes every gate of the default snake and finishes, on fresh
    seeds, where a random policy passes none. About 15 s here (``examples/train_sb3_ppo_snake.py``
    finishes after 50k steps with seed 0)."""
    over = {"observation.mode": "navigation"}
    venv = VecNormalize(make_vec_env("Snake-v0", 16, overrides=over, seed=0), gamma=0.995)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=256,
        batch_size=1024,
        n_epochs=10,
        gamma=0.995,
        learning_rate=3e-4,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0),
        seed=0,
        device="cpu",
    )
    model.learn(100_000)
    eval_env = VecNormalize(make_vec_env("Snake-v0", 4, overrides=over, seed=1000), training=False, norm_reward=False)
    eval_env.obs_rms = venv.obs_rms.copy()
    obs = eval_env.reset()
    ends: list[dict | None] = [None] * 4
    while any(e is None for e in ends):
        obs, _, dones, infos = eval_env.step(model.predict(obs, deterministic=True)[0])
        for k in np.flatnonzero(dones):
            if ends[k] is None:
                ends[k] = dict(infos[k]["episode"], end_reason=infos[k]["end_reason"])
    for e in ends:
        assert e["end_reason"] == "finished" and e["gates_passed"] == 5 and e["gates_missed"] == 0, e
    rng = np.random.default_rng(0)
    rand_env = make_vec_env("Snake-v0", 4, overrides=over, seed=1000)
    rand_env.reset()
    passed = np.zeros(4)
    done = np.zeros(4, dtype=bool)
    while not done.all():
        _, _, dones, infos = rand_env.step(rng.uniform(-1, 1, (4, 2)).astype(np.float32))
        for k in np.flatnonzero(dones & ~done):
            passed[k] = infos[k]["episode"]["gates_passed"]
        done |= dones
    assert passed.max() == 0, passed


@pytest.mark.slow
def test_ppo_learns_to_balance_the_gyrowheel():
    """Gyrowheel-v0 from the robot's own sensors: 300k steps of PPO on 16 envs (about 30 s here)
    and the deterministic policy keeps the wheel upright for whole 20 s episodes on fresh seeds,
    where a random policy lets it fall within seconds (``examples/train_sb3_ppo_gyrowheel.py``
    stays up from 200k steps with seed 0)."""
    venv = VecNormalize(make_vec_env("Gyrowheel-v0", 16, seed=0), gamma=0.99)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=256,
        batch_size=1024,
        n_epochs=10,
        gamma=0.99,
        learning_rate=3e-4,
        policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.5),
        seed=0,
        device="cpu",
    )
    model.learn(300_000)
    eval_env = VecNormalize(make_vec_env("Gyrowheel-v0", 4, seed=1000), training=False, norm_reward=False)
    eval_env.obs_rms = venv.obs_rms.copy()
    obs = eval_env.reset()
    ends: list[dict | None] = [None] * 4
    while any(e is None for e in ends):
        obs, _, dones, infos = eval_env.step(model.predict(obs, deterministic=True)[0])
        for k in np.flatnonzero(dones):
            if ends[k] is None:
                ends[k] = dict(infos[k]["episode"], end_reason=infos[k]["end_reason"])
    for e in ends:
        assert e["end_reason"] == "time_limit" and e["time_upright"] >= 19.99, e
    rng = np.random.default_rng(0)
    rand_env = make_vec_env("Gyrowheel-v0", 4, seed=1000)
    rand_env.reset()
    upright = np.zeros(4)
    done = np.zeros(4, dtype=bool)
    while not done.all():
        _, _, dones, infos = rand_env.step(rng.uniform(-1, 1, (4, 2)).astype(np.float32))
        for k in np.flatnonzero(dones & ~done):
            upright[k] = infos[k]["episode"]["time_upright"]
        done |= dones
    assert upright.max() < 5.0, upright
