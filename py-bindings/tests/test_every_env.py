"""Conformance of every registered environment (``wheelgym.env_ids()``, which in development
builds includes the test-only ``Testbed-v0``): gymnasium's env checker, observation bounds and
episode infos, SB3's ``DummyVecEnv`` equality, torchrl's spec check, bit-equality through the
server, rendering, bad actions. A new environment is covered the moment it registers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings

import gymnasium as gym
import numpy as np
import pytest

import wheelgym
from wheelgym import ActionError, ConfigError
from wheelgym.server import LocalServer

ENV_IDS = wheelgym.env_ids()
#: Control periods per episode in these tests: short, so that episodes end often.
EPISODE_STEPS = 40


def short(env_id: str) -> dict:
    """Overrides cutting episodes to ``EPISODE_STEPS`` control periods."""
    probe = wheelgym.make(env_id)
    period = probe.native.control_period
    probe.close()
    return {"task.time_limit": EPISODE_STEPS * period}


def episode_scenarios(env_id: str):
    """Overrides and step budgets under which a test sees both kinds of episode end: short
    episodes first (many time limits and, for most tasks, terminations by :func:`bang`), then,
    for a task whose terminations take longer than a short episode (the Snake's finish), its
    default episodes for as long as one of them. A test stops at the first scenario that
    showed both."""
    yield short(env_id), 6 * EPISODE_STEPS
    probe = wheelgym.make(env_id)
    steps = probe.native.max_episode_steps
    probe.close()
    yield {}, steps


def bang(space: gym.spaces.Space) -> np.ndarray:
    """The action at alternate extremes of the action space (high, low, high, ...): for the
    robots, a hard turn or push that ends an episode by termination (LineFollow loses the
    line, the Testbed puck leaves the table); for a discrete task its last choice (CartPole:
    always push right, the pole falls)."""
    if isinstance(space, gym.spaces.Discrete):
        return np.array(space.n - 1, dtype=np.int64)
    return np.where(np.arange(space.shape[0]) % 2 == 0, space.high, space.low).astype(np.float32)


def idle(space: gym.spaces.Box) -> np.ndarray:
    """The middle of the action space (for the robots: motors off), which lets an episode run
    into the time limit."""
    return ((space.low + space.high) / 2).astype(np.float32)


def phase_action(base: np.ndarray, space: gym.spaces.Space, episode: np.ndarray) -> np.ndarray:
    """Per env by its episode count mod 3: ``base`` (e.g. the baseline), :func:`bang`,
    :func:`idle`, so that episodes end by the task's terminations and by the time limit (a
    discrete task has no idle action: its baseline runs into the time limit instead)."""
    if isinstance(space, gym.spaces.Discrete):
        return np.where(episode % 3 == 1, bang(space), base).astype(np.int64)
    phase = (episode % 3)[:, None]
    return np.where(phase == 1, bang(space)[None, :], np.where(phase == 2, idle(space)[None, :], base)).astype(np.float32)


def mixed_policy(venv, episode: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """:func:`phase_action` on the baseline with a little noise."""
    space = venv.single_action_space
    base = venv.baseline_actions()
    if isinstance(space, gym.spaces.Discrete):
        flip = rng.random(base.shape) < 0.05
        return phase_action(np.where(flip, space.n - 1 - base, base), space, episode)
    noisy = np.clip(base + 0.05 * (space.high - space.low) * rng.standard_normal(base.shape), space.low, space.high)
    return phase_action(noisy, space, episode)


class _no_warnings:
    def __enter__(self):
        self._ctx = warnings.catch_warnings(record=True)
        self._w = self._ctx.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc):
        self._ctx.__exit__(*exc)
        assert not self._w, [str(w.message) for w in self._w]


@pytest.fixture(scope="module")
def server():
    with LocalServer(name=f"pytest-every-{os.getpid()}", threads=2) as s:
        yield s


def test_the_registry_has_the_shipped_environments():
    assert "LineFollow-v0" in ENV_IDS
    for env_id in ENV_IDS:
        assert f"wheelgym/{env_id}" in gym.registry


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_env_checker_passes_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    with _no_warnings() as w:
        check_env(gym.make(f"wheelgym/{env_id}").unwrapped)
        check_env(gym.make(f"wheelgym/{env_id}", render_mode="rgb_array", render_size=64).unwrapped)
        if env_id == "CartPole-v1":
            # gymnasium's own CartPole-v1 has infinite velocity bounds, and its checker warns
            # about them for it too; ours are the same by design.
            w._w[:] = [m for m in w._w if "infinity" not in str(m.message)]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observations_in_bounds_and_episode_infos_name_the_task_end_reasons(env_id):
    seen = set()
    for overrides, steps in episode_scenarios(env_id):
        venv = wheelgym.make_vec(env_id, 8, overrides=overrides, seed=3)
        names = venv.native.end_reason_names
        kinds = {name: kind for name, kind, _ in venv.native.end_reasons}
        assert names[0] == "running" and names[-1] == "time_limit" and kinds["time_limit"] == "truncation"
        space = venv.single_observation_space
        obs, _ = venv.reset(seed=3)
        rng = np.random.default_rng(0)
        episode = np.zeros(8, dtype=np.int64)
        for _ in range(steps):
            obs, rew, term, trunc, info = venv.step(mixed_policy(venv, episode, rng))
            assert obs.shape == (8,) + space.shape and all(space.contains(o) for o in obs)
            assert np.isfinite(rew).all() and not (term & trunc).any()
            if "episode" in info:
                ended = info["_episode"]
                assert np.array_equal(ended, term | trunc)
                for k in np.flatnonzero(ended):
                    reason = info["episode"]["end_reason"][k]
                    assert kinds[reason] == ("truncation" if trunc[k] else "termination"), reason
                    seen.add(reason)
                episode += ended
        venv.close()
        if "time_limit" in seen and any(kinds[r] == "termination" for r in seen):
            break
    assert "time_limit" in seen and any(kinds[r] == "termination" for r in seen), seen


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_equals_dummy_vec_env_step_for_step(env_id):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    kinds = set()
    for over, steps in episode_scenarios(env_id):
        ours = wheelgym.sb3.make_vec_env(env_id, 1, overrides=over, seed=4)
        theirs = DummyVecEnv([lambda: wheelgym.make(env_id, overrides=over, seed=4)])
        np.testing.assert_array_equal(ours.reset(), theirs.reset())
        space = ours.action_space
        episode = 0
        for _ in range(steps):
            a = phase_action(ours.baseline_actions(), space, np.array([episode]))
            (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(a), theirs.step(a.copy())
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)
            np.testing.assert_array_equal(d1, d2)
            assert i1[0].keys() == i2[0].keys()
            assert i1[0]["TimeLimit.truncated"] == i2[0]["TimeLimit.truncated"]
            if d1[0]:
                np.testing.assert_array_equal(i1[0]["terminal_observation"], i2[0]["terminal_observation"])
                assert i1[0]["end_reason"] == i2[0]["end_reason"] and i1[0]["episode"] == i2[0]["episode"]
                kinds.add(i1[0]["TimeLimit.truncated"])
                episode += 1
                if kinds == {True, False}:
                    break
        assert ours.env_method("state") == theirs.env_method("state")
        assert ours.env_method("params") == theirs.env_method("params")
        if kinds == {True, False}:
            break
    assert kinds == {True, False}, "the run must see a truncation and a termination"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torchrl_specs_check_and_a_rollout_with_partial_resets(env_id):
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    env = wheelgym.torchrl.make_env(env_id, num_envs=4, seed=0, overrides=short(env_id))
    check_env_specs(env)
    td = env.rollout(3 * EPISODE_STEPS, break_when_any_done=False)
    assert td["next", "done"].any()
    assert td["observation"].shape == (4, 3 * EPISODE_STEPS, env.observation_spec["observation"].shape[-1])
    env.close()


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_server_equals_in_process_bit_for_bit(server, env_id, mode):
    kw = dict(num_envs=5, seed=11, autoreset_mode=mode, overrides=short(env_id))
    a = wheelgym.make_vec(env_id, backend="server", server=server.name, **kw)
    b = wheelgym.make_vec(env_id, num_threads=1, **kw)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert np.array_equal(oa, ob)
    rng = np.random.default_rng(0)
    episode = np.zeros(5, dtype=np.int64)
    ends = 0
    for _ in range(3 * EPISODE_STEPS):
        act = mixed_policy(b, episode, rng)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        ia, ib = ra[4], rb[4]
        assert ia.keys() == ib.keys()
        if ib:
            ep_a = ia.get("episode", ia.get("final_info", {}).get("episode"))
            ep_b = ib.get("episode", ib.get("final_info", {}).get("episode"))
            for k in ep_b:
                assert np.array_equal(ep_a[k], ep_b[k]), k
            ends += 1
        episode += rb[2] | rb[3]
    assert ends > 0
    for k, v in b.state().items():
        assert np.array_equal(a.state()[k], v), k
    for k, v in b.params().items():
        assert np.array_equal(a.params()[k], v), k
    np.testing.assert_array_equal(a.baseline_actions(), b.baseline_actions())
    assert a.native.scene_json(3) == b.native.scene_json(3)
    a.close(), b.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_draws_the_scene_on_both_backends(server, env_id):
    kw = dict(seed=2, render_mode="rgb_array", render_size=96, render_envs=[0, 2, 3])
    a = wheelgym.make_vec(env_id, 4, backend="server", server=server.name, **kw)
    b = wheelgym.make_vec(env_id, 4, **kw)
    a.reset(seed=2), b.reset(seed=2)
    for _ in range(5):
        act = b.baseline_actions()
        a.step(act), b.step(act)
    scene = json.loads(b.native.scene_json(0))
    panels = len(scene["panels"])
    img_a, img_b = a.render(), b.render()
    assert img_b.dtype == np.uint8 and img_b.shape == (2 * 96, 2 * 96 * panels, 3)
    assert np.array_equal(img_a, img_b)
    assert len(np.unique(img_b.reshape(-1, 3), axis=0)) > 3, "the image shows something"
    single = gym.make(f"wheelgym/{env_id}", render_mode="rgb_array", render_size=64)
    single.reset(seed=0)
    assert single.render().shape == (64, 64 * panels, 3)
    a.close(), b.close(), single.close()


@pytest.mark.parametrize("size", [10**6, 0, 8, 5000, "480", True, 64.0])
def test_a_bad_render_size_is_a_config_error(size):
    env_id = ENV_IDS[0]
    with pytest.raises(ConfigError, match="render_size"):
        wheelgym.make_vec(env_id, 2, render_mode="rgb_array", render_size=size)
    with pytest.raises(ConfigError, match="render_size"):
        gym.make(f"wheelgym/{env_id}", render_mode="rgb_array", render_size=size)
    if isinstance(size, int) and not isinstance(size, bool):
        pytest.importorskip("stable_baselines3")
        with pytest.raises(ConfigError, match="render_size"):
            wheelgym.sb3.make_vec_env(env_id, 2, render_mode="rgb_array", render_size=size)


@pytest.mark.parametrize("envs", [[0, 5], [-1], [], "0", [0.5], list(range(300))])
def test_bad_render_envs_are_a_config_error(envs):
    with pytest.raises(ConfigError, match="render_envs"):
        wheelgym.make_vec(ENV_IDS[0], 300 if len(envs) == 300 else 2, render_mode="rgb_array", render_envs=envs)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_actions_raise_action_error_and_step_nothing(env_id):
    venv = wheelgym.make_vec(env_id, 3, seed=1)
    ref = wheelgym.make_vec(env_id, 3, seed=1)
    venv.reset(seed=1), ref.reset(seed=1)
    space = venv.single_action_space
    good = venv.baseline_actions()
    if isinstance(space, gym.spaces.Discrete):
        # Integer choices: out-of-range values, floats, wrong shapes and types are refused.
        for bad in (np.array([0, space.n, 0]), np.array([0, -1, 0]), good.astype(np.float32), good[:2], "actions"):
            with pytest.raises(ActionError, match="action"):
                venv.step(bad)
        for k, v in ref.state().items():
            assert np.array_equal(venv.state()[k], v), f"a refused step changed {k}"
        assert np.array_equal(venv.step(good.astype(np.int32))[0], ref.step(good)[0])
        venv.close(), ref.close()
        return
    for index in range(space.shape[0]):
        for bad in (np.nan, np.inf, -np.inf, space.high[index] + 0.01, space.low[index] - 0.01):
            a = good.copy()
            a[1, index] = bad
            with pytest.raises(ActionError, match=f"env 1, entry {index}"):
                venv.step(a)
    for bad in (good.astype(np.float64), good[:2], good[:, :1], good.tolist(), good.astype(np.int32), "actions"):
        with pytest.raises(ActionError, match="actions"):
            venv.step(bad)
    for k, v in ref.state().items():
        assert np.array_equal(venv.state()[k], v), f"a refused step changed {k}"
    # A valid non-contiguous array is accepted; both go on alike.
    strided = np.empty((3, 2 * space.shape[0]), dtype=np.float32)[:, ::2]
    strided[:] = good
    o1 = venv.step(strided)[0].copy()
    o2 = ref.step(good)[0].copy()
    assert np.array_equal(o1, o2)
    venv.close(), ref.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_config_reference_names_every_section(env_id):
    ref = wheelgym.config_reference(env_id)
    assert ref.startswith(f"# {env_id} configuration keys")
    assert "| Key | Meaning | Unit | Default | Range | Randomizable |" in ref


def test_the_env_id_is_required_as_in_gymnasium_make():
    with pytest.raises(TypeError):
        wheelgym.make_vec(num_envs=2)
    with pytest.raises(TypeError):
        wheelgym.make()
    pytest.importorskip("stable_baselines3")
    with pytest.raises(TypeError):
        wheelgym.sb3.make_vec_env(num_envs=2)
    pytest.importorskip("torchrl")
    with pytest.raises(TypeError):
        wheelgym.torchrl.make_env(num_envs=2)


def test_an_unknown_env_id_is_a_config_error_listing_the_ids():
    with pytest.raises(ConfigError, match="LineFollow-v0"):
        wheelgym.make_vec("LineFolow-v0", 2)
    with pytest.raises(ConfigError, match="unknown environment id `Cartpole-v1`.*CartPole-v1"):
        wheelgym.make_vec("Cartpole-v1", 2)


def test_too_many_envs_is_a_config_error_and_the_process_goes_on():
    for env_id in ENV_IDS:
        with pytest.raises(ConfigError, match="at most 16777216"):
            wheelgym.make_vec(env_id, num_envs=10**9)
    venv = wheelgym.make_vec(ENV_IDS[0], 2)
    venv.reset()
    venv.close()


def test_a_batch_beyond_the_memory_is_a_memory_error_and_the_process_goes_on():
    """Under an address-space limit of 2 GB, ten million envs (about 5 GB) cannot be
    allocated: MemoryError naming what was asked and what it needs, then the interpreter
    goes on (in a child process, so that the limit stays there)."""
    code = textwrap.dedent(
        """
        import resource, wheelgym
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
        for env_id in wheelgym.env_ids():
            try:
                wheelgym.make_vec(env_id, num_envs=10_000_000)
            except MemoryError as e:
                assert "10000000 envs" in str(e) and "needs about" in str(e), e
                print("memory error:", e)
            else:
                raise SystemExit(f"{env_id}: no MemoryError")
        v = wheelgym.make_vec(wheelgym.env_ids()[0], 4)
        v.reset()
        print("still alive")
        """
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr + r.stdout
    assert r.stdout.count("memory error:") == len(ENV_IDS) and "still alive" in r.stdout
