"""CartPole-v1 (issue 15, item 1): gymnasium's CartPoleEnv exactly, on wheelgym's batch, with
discrete actions on every layer."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.classic_control import CartPoleEnv

import wheelgym
from wheelgym import ActionError


def test_it_steps_as_gymnasiums_cartpole_from_the_same_states_and_actions():
    """From the same state and action, every step of 64 envs equals gymnasium's CartPoleEnv:
    the float64 state to 1e-15, the float32 observation, reward, terminated, over whole episodes
    of random actions. The state is the same bit for bit in nearly every step: wheelgym's sine
    and cosine of the pole's angle (a polynomial on SIMD lanes, `env_core::math::sin_cos_small`)
    are correctly rounded but for about 6 in 10**5 arguments, and glibc's `math.sin` rounds
    about 3 in 10**3 of them the wrong way; a last-bit difference stays in the last bits over
    these episodes."""
    n = 64
    venv = wheelgym.make_vec("CartPole-v1", n, seed=0)
    obs, _ = venv.reset(seed=3)
    refs = [CartPoleEnv() for _ in range(n)]
    for i, r in enumerate(refs):
        r.reset(seed=i)
        r.state = np.array([venv.state()[k][i] for k in ("x", "x_dot", "theta", "theta_dot")])
    rng = np.random.default_rng(0)
    alive = np.ones(n, dtype=bool)
    steps = exact = compared = 0
    while alive.any() and steps < 500:
        a = rng.integers(0, 2, n)
        obs, rew, term, trunc, _ = venv.step(a)
        s = venv.state()
        state = np.stack([s["x"], s["x_dot"], s["theta"], s["theta_dot"]], axis=1)
        for i in np.flatnonzero(alive):
            o, r, t, _, _ = refs[i].step(int(a[i]))
            assert np.allclose(state[i], refs[i].state, rtol=1e-15, atol=1e-15), (steps, i)
            exact += bool((state[i] == refs[i].state).all())
            compared += 1
            assert np.allclose(obs[i], o, rtol=2e-7, atol=0.0), (steps, i)
            assert rew[i] == r == 1.0 and bool(term[i]) == t, (steps, i)
            if t or trunc[i]:
                alive[i] = False  # compared up to its first episode's end
        steps += 1
    assert steps > 8, "random actions tip the pole within tens of steps"
    assert exact >= 0.98 * compared, f"only {exact} of {compared} steps bit for bit gymnasium's"


def test_its_spaces_limits_and_episode_are_gymnasiums():
    ours = gym.make("wheelgym/CartPole-v1")
    theirs = gym.make("CartPole-v1")
    assert ours.action_space == theirs.action_space == gym.spaces.Discrete(2)
    assert np.array_equal(ours.observation_space.low, theirs.observation_space.low)
    assert np.array_equal(ours.observation_space.high, theirs.observation_space.high)
    assert ours.unwrapped.native.max_episode_steps == 500 == theirs.spec.max_episode_steps
    venv = wheelgym.make_vec("CartPole-v1", 8, seed=1)
    assert venv.single_action_space == gym.spaces.Discrete(2)
    assert venv.action_space == gym.spaces.MultiDiscrete([2] * 8)
    obs, _ = venv.reset(seed=1)
    assert (np.abs(obs) < 0.05).all()
    # The baseline (a switching line on the state) balances the pole for the whole episode.
    e = venv.evaluate(seed=1)
    assert (e.end_reasons == "time_limit").all() and (e.returns == 500.0).all()
    a = venv.baseline_actions()
    assert a.dtype == np.int64 and a.shape == (8,) and set(a.tolist()) <= {0, 1}


def test_discrete_actions_are_checked_on_every_layer():
    venv = wheelgym.make_vec("CartPole-v1", 4, seed=0)
    venv.reset(seed=0)
    before = venv.state()
    for bad, match in [
        (np.array([0, 1, 2, 0]), r"env 2: expected an integer in \[0, 1\].*got 2"),
        (np.array([0, -1, 0, 0]), "env 1"),
        (np.array([0.0, 1.0, 0.0, 1.0], dtype=np.float32), "integer dtype"),
        (np.array([0, 1, 0]), r"shape \(4,\)"),
        ("left", r"shape \(4,\)"),
        (np.array(["a", "b", "c", "d"]), "integer dtype"),
    ]:
        with pytest.raises(ActionError, match=match):
            venv.step(bad)
    after = venv.state()
    assert all(np.array_equal(before[k], after[k]) for k in before), "nothing stepped"
    venv.step(venv.action_space.sample())
    venv.step(np.array([[1], [0], [1], [0]], dtype=np.int32))
    # The native batch refuses non-integral float rows too.
    with pytest.raises(ActionError, match="integer in"):
        venv.unwrapped.native.step(np.array([[0.5], [0.0], [1.0], [0.0]], dtype=np.float32))
    one = gym.make("wheelgym/CartPole-v1")
    one.reset(seed=0)
    one.step(1)
    one.step(np.int64(0))
    with pytest.raises(ActionError):
        one.step(2)
    with pytest.raises(ActionError):
        one.step(0.5)


def test_discrete_actions_of_every_integer_dtype_and_layout_step_alike():
    """int64 and int32 go through the one-pass native check, other integer dtypes through
    numpy's: every dtype, a strided view and a [K, 1] column give the same trajectory, and
    the first bad env is named whichever path checked it."""
    choices = np.random.default_rng(1).integers(0, 2, size=(30, 6))
    runs = []
    for convert in (
        lambda a: a.astype(np.int64),
        lambda a: a.astype(np.int32),
        lambda a: a.astype(np.uint8),
        lambda a: a.astype(np.int16),
        lambda a: np.repeat(a.astype(np.int64), 2)[::2],  # strided
        lambda a: a.astype(np.int32)[:, None],
    ):
        venv = wheelgym.make_vec("CartPole-v1", 6, seed=4)
        venv.reset(seed=4)
        runs.append([venv.step(convert(c))[0].copy() for c in choices])
    for run in runs[1:]:
        assert all(np.array_equal(x, y) for x, y in zip(runs[0], run))
    venv = wheelgym.make_vec("CartPole-v1", 6, seed=4)
    venv.reset(seed=4)
    for dtype in (np.int64, np.int32, np.int16, np.uint8):
        with pytest.raises(ActionError, match=r"env 3: .*got 7"):
            venv.step(np.array([0, 1, 1, 7, 9, 0], dtype=dtype))
    with pytest.raises(ActionError, match=r"env 4: .*got -1"):
        venv.step(np.array([0, 1, 1, 0, -1, 0], dtype=np.int32))


def test_sb3_and_torchrl_take_discrete_actions():
    pytest.importorskip("stable_baselines3")
    from wheelgym.sb3 import make_vec_env

    v = make_vec_env("CartPole-v1", num_envs=4, seed=0)
    assert v.action_space == gym.spaces.Discrete(2)
    v.reset()
    obs, rew, done, info = v.step(np.array([0, 1, 1, 0]))
    assert obs.shape == (4, 4) and (rew == 1.0).all()
    with pytest.raises(ActionError):
        v.step(np.array([0, 3, 1, 0]))
    v.close()
    pytest.importorskip("torchrl")
    import torch

    from wheelgym.torchrl import make_env

    t = make_env("CartPole-v1", num_envs=4, seed=0)
    assert t.action_spec.n == 2 and t.action_spec.dtype == torch.int64
    td = t.rollout(20, break_when_any_done=False)
    assert td["next", "reward"].shape == (4, 20, 1)
    assert t.baseline_actions().dtype == torch.int64
    t.close()


def test_over_the_server_it_equals_in_process():
    a = wheelgym.make_vec("CartPole-v1", 6, seed=2, backend="server")
    b = wheelgym.make_vec("CartPole-v1", 6, seed=2)
    assert a.single_action_space == gym.spaces.Discrete(2)
    oa, _ = a.reset(seed=2)
    ob, _ = b.reset(seed=2)
    assert np.array_equal(oa, ob)
    rng = np.random.default_rng(1)
    for _ in range(60):
        act = rng.integers(0, 2, 6)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            assert np.array_equal(x, y)
    with pytest.raises(ActionError):
        a.step(np.array([0, 1, 2, 0, 0, 0]))
    a.step(a.baseline_actions())
    a.close()
    b.close()
