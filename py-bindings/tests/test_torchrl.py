"""wheelgym.torchrl: the native batch as a torchrl EnvBase."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")
pytest.importorskip("tensordict")

import torchrl  # noqa: E402
from tensordict import TensorDict  # noqa: E402
from torchrl.envs import EnvBase  # noqa: E402
from torchrl.envs.utils import check_env_specs, step_mdp  # noqa: E402

import wheelgym  # noqa: E402
import wheelgym.torchrl as wt  # noqa: E402

try:
    from torchrl.collectors import Collector
except ImportError:  # pragma: no cover - older torchrl
    from torchrl.collectors import SyncDataCollector as Collector

REPO = Path(__file__).resolve().parents[2]
RANDOMIZED = REPO / "configs" / "line_follow_randomized.toml"
SHORT = {"task.time_limit": 0.3}  # 30 steps


@pytest.fixture(autouse=True)
def _seed_torch():
    """``env.rand_action`` and the random policy of rollouts draw from torch's global RNG."""
    state = torch.random.get_rng_state()
    torch.manual_seed(0)
    yield
    torch.random.set_rng_state(state)


def forward(td, value: float = 0.3):
    """A gentle straight-ahead action: the robot keeps the line for a 0.3-s episode."""
    return td.set("action", torch.full((td.batch_size[0], 2), value))


def random_actions(n: int, steps: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(steps, n, 2, generator=g) * 2 - 1


class ReplayPolicy:
    """Plays pre-drawn actions, one row per call."""

    def __init__(self, actions: torch.Tensor) -> None:
        self.actions, self.t = actions, 0

    def __call__(self, td):
        td["action"] = self.actions[self.t].clone()
        self.t += 1
        return td


# ---------------------------------------------------------------------------- construction, specs
def test_module_is_not_shadowed():
    assert torchrl.__name__ == "torchrl" and sys.modules["torchrl"] is torchrl
    assert wt.__name__ == "wheelgym.torchrl" and wt is not torchrl
    assert issubclass(wt.WheelgymTorchRLEnv, EnvBase)


def test_specs_match_gymnasium_spaces():
    env = wt.make_env("LineFollow-v0", num_envs=5)
    venv = wheelgym.make_vec("LineFollow-v0", 5)
    assert isinstance(env, EnvBase) and env.batch_size == torch.Size([5])
    obs = env.observation_spec["observation"]
    assert obs.shape == (5, 4) and obs.dtype == torch.float32
    for k in range(4):
        assert torch.all(obs.space.low[:, k] == float(venv.single_observation_space.low[k]))
        assert torch.all(obs.space.high[:, k] == float(venv.single_observation_space.high[k]))
    act = env.action_spec
    assert act.shape == (5, 2) and act.dtype == torch.float32
    assert torch.all(act.space.low == -1) and torch.all(act.space.high == 1)
    assert env.reward_spec.shape == (5, 1) and env.reward_spec.dtype == torch.float32
    for key in ("done", "terminated", "truncated"):
        spec = env.full_done_spec[key]
        assert spec.shape == (5, 1) and spec.dtype == torch.bool
    assert env.observation_names == venv.observation_names
    assert env.action_names == venv.action_names
    env.close()
    venv.close()


def test_check_env_specs():
    env = wt.make_env("LineFollow-v0", num_envs=4, overrides=SHORT)
    check_env_specs(env)
    check_env_specs(env, seed=3, break_when_any_done="both")


def test_prefixed_id_and_privileged_observation_spec():
    env = wt.make_env("wheelgym/LineFollow-v0", 2, overrides={"observation.mode": "privileged"})
    spec = env.observation_spec["observation"]
    assert spec.shape[-1] == 11
    assert torch.isinf(spec.space.high[0]).any()  # unbounded entries stay unbounded
    check_env_specs(env)


# ---------------------------------------------------------------------------- resets
def test_rollout_with_partial_resets():
    n, steps, limit = 6, 200, 30
    env = wt.make_env("LineFollow-v0", num_envs=n, overrides=SHORT, seed=1)
    td = env.reset()
    first_obs = td["observation"][0].clone()  # the default start is deterministic
    # Stagger the episodes: step every env 10 times, then restart the even ones.
    for _ in range(10):
        td = step_mdp(env.step(env.rand_action(td)))
    mask = torch.tensor([k % 2 == 0 for k in range(n)])
    before = td["observation"].clone()
    td["_reset"] = mask.unsqueeze(-1)
    td = env.reset(td)
    assert torch.equal(td["observation"][~mask], before[~mask])  # the others were not reset
    assert torch.equal(td["observation"][mask], first_obs.expand(int(mask.sum()), -1))
    ro = env.rollout(steps, tensordict=td, auto_reset=False, break_when_any_done=False)
    assert ro.batch_size == torch.Size([n, steps])
    done = ro["next", "done"].squeeze(-1)
    assert torch.equal(done, ro["next", "terminated"].squeeze(-1) | ro["next", "truncated"].squeeze(-1))
    partial = [t for t in range(steps) if done[:, t].any() and not done[:, t].all()]
    assert partial, "no step where only some envs ended"
    for k in range(n):
        ends = torch.nonzero(done[k]).flatten().tolist()
        assert len(ends) >= 5, "several episode ends per env"
        # Each env ran its own 30-step episodes (or lost the line earlier): an env reset by
        # mistake alongside another would end at the wrong step.
        starts = [(limit - 10 if k % 2 else limit) - 1] + [e + limit for e in ends[:-1]]
        for s, e in zip(starts, ends):
            trunc = bool(ro["next", "truncated"][k, e])
            assert e == s if trunc else e <= s
        # After each end the env starts afresh; in between, the observation carries over.
        for e in ends:
            if e + 1 < steps:
                assert torch.equal(ro["observation"][k, e + 1], first_obs)
        cont = [t for t in range(steps - 1) if not done[k, t]]
        assert torch.equal(ro["next", "observation"][k, cont], ro["observation"][k, [t + 1 for t in cont]])
    assert not ro["done"].any()  # the root (pre-step) flags are False: ended envs were reset
    env.close()


def test_reset_mask_shapes_and_flags():
    n = 4
    env = wt.make_env("LineFollow-v0", num_envs=n, overrides=SHORT)
    td = env.reset()
    assert not td["done"].any()
    for _ in range(30):
        td = step_mdp(env.step(forward(td)))
    assert td["done"].all() and td["truncated"].all() and not td["terminated"].any()  # time limit
    first = env.reset()["observation"].clone()
    for _ in range(30):
        td = step_mdp(env.step(forward(td)))
    final = td["observation"].clone()
    expected = torch.ones(n, dtype=torch.bool)
    # "_reset" of shape [N] and [N, 1], as torchrl's rollouts and collectors write it.
    for mask in (torch.tensor([True, False, False, True]), torch.tensor([[False], [True], [False], [False]])):
        flat = mask.reshape(n)
        td = env.reset(td.set("_reset", mask))
        expected &= ~flat
        assert torch.equal(td["done"].reshape(n), expected)
        assert torch.equal(td["observation"][~expected], first[~expected])
        assert torch.equal(td["observation"][expected], final[expected])  # the others keep theirs
        assert "_reset" not in td.keys()
    # Env 2 was not reset: stepping still needs its reset first.
    with pytest.raises(wheelgym.WheelgymError, match="reset"):
        env.step(forward(td))
    td = env.reset(td.set("_reset", torch.tensor([False, False, True, False])))
    assert not td["done"].any()
    env.step(forward(td))
    td = env.reset()  # full reset
    assert not td["done"].any() and not td["truncated"].any()
    assert torch.equal(td["observation"], first)
    env.close()


def test_step_after_episode_end_needs_reset():
    env = wt.make_env("LineFollow-v0", num_envs=2, overrides=SHORT)
    td = env.reset()
    for _ in range(30):
        td = step_mdp(env.step(forward(td)))
    assert td["done"].all()
    with pytest.raises(wheelgym.WheelgymError, match="reset"):
        env.step(forward(td))


# ---------------------------------------------------------------------------- equality with gymnasium
@pytest.mark.parametrize("overrides", [SHORT, {"task.time_limit": 1.0}])
def test_matches_gymnasium_vector_env(overrides):
    n, steps = 8, 150
    actions = random_actions(n, steps, seed=7)
    env = wt.make_env("LineFollow-v0", num_envs=n, config=RANDOMIZED, overrides=overrides, seed=11)
    ro = env.rollout(steps, ReplayPolicy(actions), break_when_any_done=False)
    venv = wheelgym.make_vec("LineFollow-v0", n, config=RANDOMIZED, overrides=overrides, seed=11, autoreset_mode="disabled")
    obs, _ = venv.reset()
    assert np.array_equal(ro["observation"][:, 0].numpy(), obs)
    resets = 0
    for t in range(steps):
        assert torch.equal(ro["action"][:, t], actions[t])
        obs, rew, term, trunc, _ = venv.step(actions[t].numpy())
        assert np.array_equal(ro["next", "observation"][:, t].numpy(), obs), t
        assert np.array_equal(ro["next", "reward"][:, t, 0].numpy(), rew), t
        assert np.array_equal(ro["next", "terminated"][:, t, 0].numpy(), term), t
        assert np.array_equal(ro["next", "truncated"][:, t, 0].numpy(), trunc), t
        done = term | trunc
        if done.any() and t + 1 < steps:
            resets += 1
            obs, _ = venv.reset(options={"reset_mask": done.copy()})
            assert np.array_equal(ro["observation"][:, t + 1].numpy(), obs), t
    assert resets >= 3
    env.close()
    venv.close()


# ---------------------------------------------------------------------------- seeding
def test_set_seed():
    env = wt.make_env("LineFollow-v0", num_envs=3, config=RANDOMIZED, seed=0)
    nxt = env.set_seed(5)
    assert isinstance(nxt, int) and nxt != 5
    obs5 = env.reset()["observation"]
    fresh = wt.make_env("LineFollow-v0", num_envs=3, config=RANDOMIZED, seed=5)
    assert torch.equal(obs5, fresh.reset()["observation"])
    acts = random_actions(3, 20)
    a = env.rollout(20, ReplayPolicy(acts))  # resets again: the second episode of stream 5
    env.set_seed(5)
    b = env.rollout(20, ReplayPolicy(acts))
    fresh2 = wt.make_env("LineFollow-v0", num_envs=3, config=RANDOMIZED, seed=5)
    c = fresh2.rollout(20, ReplayPolicy(acts))
    assert torch.equal(b["next", "observation"], c["next", "observation"])
    assert not torch.equal(a["observation"][:, 0], b["observation"][:, 0])  # streams advanced without set_seed
    other = wt.make_env("LineFollow-v0", num_envs=3, config=RANDOMIZED, seed=6)
    assert not torch.equal(other.reset()["observation"], obs5)
    # A pending seed applies at each env's own next reset, also when that reset is partial.
    env.set_seed(9)
    env.reset(TensorDict({"_reset": torch.tensor([True, False, False])}, batch_size=[3]))
    td = env.reset()
    ref = wt.make_env("LineFollow-v0", num_envs=3, config=RANDOMIZED, seed=9).reset()["observation"]
    assert torch.equal(td["observation"][1:], ref[1:])
    assert not torch.equal(td["observation"][0], ref[0])  # env 0 drew its second episode of stream 9


def test_seed_errors():
    with pytest.raises(wheelgym.ConfigError):
        wt.make_env("LineFollow-v0", seed=-1)
    env = wt.make_env("LineFollow-v0")
    with pytest.raises(wheelgym.ConfigError):
        env.set_seed(-3)


# ---------------------------------------------------------------------------- copies
def test_stored_tensordicts_unchanged_by_later_steps():
    n = 4
    env = wt.make_env("LineFollow-v0", num_envs=n)
    td0 = env.reset()
    obs0 = td0["observation"].clone()
    td1 = env.step(env.rand_action(td0.clone()))
    stored = {k: td1["next", k].clone() for k in ("observation", "reward", "terminated", "truncated", "done")}
    bufs = env.native.buffers()
    for k in ("observation", "reward", "terminated", "truncated"):
        for b in bufs.values():
            assert not np.shares_memory(td1["next", k].numpy(), b)
    td2 = env.step(env.rand_action(step_mdp(td1)))
    assert not torch.equal(td2["next", "observation"], stored["observation"])  # the buffers did change
    assert torch.equal(td0["observation"], obs0)
    for k, v in stored.items():
        assert torch.equal(td1["next", k], v), k
    # Same through a rollout: every stored step differs from the last.
    ro = env.rollout(5, break_when_any_done=False)
    assert not torch.equal(ro["next", "observation"][:, 0], ro["next", "observation"][:, -1])


def test_actions_passed_without_copy():
    env = wt.make_env("LineFollow-v0", num_envs=3)
    seen = []

    class Spy:
        def __init__(self, inner):
            self.inner = inner

        def __getattr__(self, name):
            return getattr(self.inner, name)

        def step(self, a):
            seen.append(a)
            return self.inner.step(a)

    td = env.reset()
    action = torch.zeros(3, 2)
    td["action"] = action
    env._batch = Spy(env._batch)
    env.step(td)
    assert seen[0].dtype == np.float32 and seen[0].flags.c_contiguous
    assert np.shares_memory(seen[0], action.numpy())
    # Other dtypes and layouts are converted.
    td = step_mdp(td)
    td["action"] = torch.zeros(2, 3, dtype=torch.float64).T
    env.step(td)
    assert seen[1].dtype == np.float32 and seen[1].flags.c_contiguous


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 1.5, -1.01])
def test_bad_actions_raise_and_leave_state_unchanged(bad):
    n = 3
    env = wt.make_env("LineFollow-v0", num_envs=n, config=RANDOMIZED, seed=2)
    twin = wt.make_env("LineFollow-v0", num_envs=n, config=RANDOMIZED, seed=2)
    acts = random_actions(n, 6, seed=3)
    td, tw = env.reset(), twin.reset()
    for t in range(3):
        td = step_mdp(env.step(td.set("action", acts[t].clone())))
        tw = step_mdp(twin.step(tw.set("action", acts[t].clone())))
    state = env.state()
    a = acts[3].clone()
    a[1, 0] = bad
    with pytest.raises(wheelgym.ActionError):
        env.step(td.clone().set("action", a))
    assert all(np.array_equal(state[k], v) for k, v in env.state().items())
    for t in range(3, 6):
        td = env.step(td.set("action", acts[t].clone()))
        tw = twin.step(tw.set("action", acts[t].clone()))
        assert torch.equal(td["next", "observation"], tw["next", "observation"])
        assert torch.equal(td["next", "reward"], tw["next", "reward"])
        td, tw = step_mdp(td), step_mdp(tw)


def test_wrong_action_shape():
    env = wt.make_env("LineFollow-v0", num_envs=2)
    td = env.reset()
    td["action"] = torch.zeros(2, 3)
    with pytest.raises(wheelgym.ActionError, match="shape"):
        env.step(td)


def test_config_errors():
    with pytest.raises(wheelgym.ConfigError, match="backend"):
        wt.make_env("LineFollow-v0", backend="grpc")
    with pytest.raises(wheelgym.ConfigError, match="server"):
        wt.make_env("LineFollow-v0", server="local")
    with pytest.raises(wheelgym.ConfigError, match="num_envs"):
        wt.make_env("LineFollow-v0", num_envs=0)
    with pytest.raises(wheelgym.ConfigError, match="robot.platform_mass"):
        wt.make_env("LineFollow-v0", overrides={"robot.platform_mass": -3.0})
    with pytest.raises(wheelgym.ConfigError):
        wt.make_env("Nope-v0")


def test_partial_steps_refused():
    env = wt.make_env("LineFollow-v0", num_envs=2)
    td = env.rand_action(env.reset())
    td["_step"] = torch.tensor([True, False])
    with pytest.raises(NotImplementedError, match="partial steps"):
        env.step(td)


def test_close():
    env = wt.make_env("LineFollow-v0", num_envs=2)
    env.reset()
    env.close()
    assert env.native.closed
    with pytest.raises(wheelgym.WheelgymError, match="closed"):
        env.reset()


# ---------------------------------------------------------------------------- collectors
def test_collector():
    n, per_env = 4, 50
    env = wt.make_env("LineFollow-v0", num_envs=n, overrides=SHORT, seed=3)
    collector = Collector(env, None, frames_per_batch=n * per_env, total_frames=3 * n * per_env)
    batches = [b.clone() for b in collector]
    collector.shutdown()
    assert len(batches) == 3
    data = torch.cat(batches, dim=1)
    assert data.batch_size == torch.Size([n, 3 * per_env])
    done = data["next", "done"].squeeze(-1)
    assert done.sum() >= 3 * n
    # Consecutive frames chain, across the collector's batches too: next obs = following obs
    # unless the episode ended (then the env was reset).
    for k in range(n):
        cont = [t for t in range(3 * per_env - 1) if not done[k, t]]
        assert torch.equal(data["next", "observation"][k, cont], data["observation"][k, [t + 1 for t in cont]])
    # Trajectory ids change exactly after an end.
    traj = data["collector", "traj_ids"]
    assert torch.equal(traj[:, 1:] != traj[:, :-1], done[:, :-1])
    # Stored batches were not overwritten by the later ones.
    assert not torch.equal(batches[0]["observation"], batches[2]["observation"])


# ---------------------------------------------------------------------------- training
def _load_example():
    path = REPO / "examples" / "train_torchrl_ppo.py"
    spec = importlib.util.spec_from_file_location("train_torchrl_ppo", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _Constant:
    """A policy that always applies the same action to both motors."""

    def __init__(self, value: float) -> None:
        self.value = value

    def __call__(self, td):
        return td.set("action", torch.full((td.batch_size[0], 2), self.value))


@pytest.mark.slow
def test_ppo_learns_to_follow_the_line_through_the_first_curve(tmp_path):
    """150k frames of seeded PPO (ClipPPOLoss, GAE, Collector; 8 envs x 256 steps, 10 epochs
    of minibatches of 512, initial std 0.37) on 5-s episodes: the deterministic policy
    follows the oval through its first curve (return > 4). Driving straight reaches the curve
    and loses the line there: no constant action earns more than ~3.2, a random policy about
    -0.3, the baseline controller 5.2. About 60 s here; seed 0 reaches 7.4 at 100k frames
    (seeds 1-3 at 150k: 6.7, 7.7, 8.1)."""
    ex = _load_example()
    over = {"task.time_limit": 5.0}
    r = ex.train(
        total_frames=150_000,
        num_envs=8,
        seed=0,
        out=tmp_path,
        overrides=over,
        steps_per_env=256,
        epochs=10,
        minibatch_size=512,
        init_std=0.37,
        log=None,
    )
    constant = max(ex.evaluate_policy(_Constant(c), 8, 10_000, over).mean() for c in (0.4, 0.7, 1.0))
    assert constant < 3.5, constant
    assert r["return_random"] < 0.2, r
    assert r["return_trained"] > 4.0 and r["return_trained"] > constant + 1.0, (r, constant)
    actor, env = ex.load_policy(r["path"], num_envs=2)
    td = env.rollout(10, actor)
    assert td["action"].abs().max() <= 1
