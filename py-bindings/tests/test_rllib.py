"""wheelgym on Ray RLlib (its new API stack): env runners stepping native batches, in-process or
on env servers, PPO training iterations, seeds per runner, bad env_config, and the example.

RLlib pins its own gymnasium, so these run in their own environment (``bash .ci/setup-rllib``,
then ``.venv-rllib/bin/python -m pytest py-bindings/tests/test_rllib.py``; ``.ci/check`` does
both). Elsewhere they are skipped, unless ``WHEELGYM_REQUIRE_RLLIB=1`` makes a missing Ray a
failure (as in CI).
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np
import pytest

if os.environ.get("WHEELGYM_REQUIRE_RLLIB") == "1":
    import ray.rllib  # noqa: F401  (a failure here, not a skip)
else:
    pytest.importorskip("ray.rllib")

import ray  # noqa: E402
from ray.rllib.algorithms.ppo import PPOConfig  # noqa: E402

import wheelgym  # noqa: E402
import wheelgym.rllib  # noqa: E402
from wheelgym import ConfigError, WheelgymEnv, WheelgymVectorEnv  # noqa: E402

from conftest import REPO  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    """A local Ray instance with two CPUs (one per env runner), for the module."""
    ray.init(num_cpus=2, include_dashboard=False, logging_level="ERROR", log_to_driver=False)
    yield
    ray.shutdown()


def small_ppo(name: str, env_config: dict, runners: int, envs: int, seed: int = 0) -> PPOConfig:
    """PPO with a train batch of one fragment of 32 steps per env of every runner, one epoch."""
    return (
        PPOConfig()
        .environment(name, env_config=env_config)
        .env_runners(num_env_runners=runners, num_envs_per_env_runner=envs,
                     gym_env_vectorize_mode="vector_entry_point", rollout_fragment_length=32)
        .training(train_batch_size_per_learner=32 * envs * runners, minibatch_size=64, num_epochs=1)
        .rl_module(model_config={"fcnet_hiddens": [16]})
        .debugging(seed=seed)
    )


# ----------------------------------------------------------------------------- without Ray's runners
def test_make_env_gives_the_native_batch_or_a_single_env():
    v = wheelgym.rllib.make_env("LineFollow-v0", {"num_envs": 3, "seed": 5})
    try:
        assert isinstance(v, WheelgymVectorEnv) and v.num_envs == 3 and v.backend == "inprocess"
        assert v.metadata["autoreset_mode"].name == "NEXT_STEP"  # what RLlib's runner expects
        ref = wheelgym.make_vec("LineFollow-v0", num_envs=3, seed=5)
        np.testing.assert_array_equal(v.reset()[0], ref.reset()[0])
        ref.close()
    finally:
        v.close()
    e = wheelgym.rllib.make_env("CartPole-v1", {"seed": 2})
    assert isinstance(e, WheelgymEnv)
    e.close()


@pytest.mark.parametrize(
    "env_config, words",
    [
        ({"num_envs": 2, "bogus": 1}, ["bogus", "unknown key"]),
        ({"num_envs": 2, "overrides": {"robot.no_such_key": 1.0}}, ["no_such_key"]),
        ({"num_envs": 2, "backend": "carrier-pigeon"}, ["backend"]),
        ({"server": "x"}, ["server", "vector_entry_point"]),
    ],
)
def test_a_bad_env_config_is_a_config_error_naming_it(env_config, words):
    with pytest.raises(ConfigError) as e:
        wheelgym.rllib.make_env("LineFollow-v0", env_config)
    for w in words:
        assert w in str(e.value)
    with pytest.raises(ConfigError):
        wheelgym.rllib.check_env_config("wheelgym/LineFollow-v0", {k: v for k, v in env_config.items() if k != "num_envs"}
                                        if "server" not in env_config else {"bogus": 1})


def test_register_rejects_an_unknown_env(cluster):
    with pytest.raises(ConfigError, match="NoSuchEnv-v0"):
        wheelgym.rllib.register("NoSuchEnv-v0")
    assert wheelgym.rllib.register("wheelgym/CartPole-v1") == "wheelgym/CartPole-v1"
    assert wheelgym.rllib.register("CartPole-v1", name="cartpole") == "cartpole"


# ----------------------------------------------------------------------------- PPO on env runners
def test_one_ppo_iteration_on_two_runners_each_with_its_native_batch(cluster):
    name = wheelgym.rllib.register("LineFollow-v0")
    algo = small_ppo(name, {"seed": 0}, runners=2, envs=4).build_algo()
    try:
        r = algo.train()
        # Each of the two runners sampled its 4 envs x 32 steps (RLlib may round up a little).
        assert r["env_runners"]["num_env_steps_sampled"] >= 2 * 4 * 32
        learner = r["learners"]["default_policy"]
        for key in ("policy_loss", "vf_loss", "total_loss"):
            assert np.isfinite(learner[key]), (key, learner[key])
        kinds = algo.env_runner_group.foreach_env_runner(
            lambda runner: (type(runner.env.unwrapped).__name__, runner.env.unwrapped.num_envs,
                            runner.env.unwrapped._batch.num_threads),
            local_env_runner=False,
        )
        assert kinds == [("WheelgymVectorEnv", 4, 1)] * 2
    finally:
        algo.stop()


def test_each_runner_samples_its_own_reproducible_seed_stream(cluster, configs_dir):
    """With config.debugging(seed=s), runner i's batch starts from reset(seed=s + i): its first
    observations are make_vec's for that seed (a randomized scenario, so that seeds differ).
    And the episodes keep each step's observations, not views the next step overwrites."""
    cfg = str(configs_dir / "line_follow_randomized.toml")
    name = wheelgym.rllib.register("LineFollow-v0")
    algo = small_ppo(name, {"config": cfg}, runners=2, envs=3, seed=11).build_algo()
    try:
        firsts = algo.env_runner_group.foreach_env_runner(
            lambda runner: (runner.worker_index,
                            [(np.asarray(e.get_observations(slice(None))), np.asarray(e.get_actions(0)))
                             for e in runner.sample(num_timesteps=3, random_actions=True)]),
            local_env_runner=False,
        )
    finally:
        algo.stop()
    assert sorted(i for i, _ in firsts) == [1, 2]
    for index, episodes in firsts:
        obs = np.stack([o for o, _ in episodes])
        actions = np.stack([a for _, a in episodes])
        assert obs.shape == (3, 2, 4)  # per env: the reset observation and one step's
        ref = wheelgym.make_vec("LineFollow-v0", num_envs=3, config=cfg)
        np.testing.assert_array_equal(obs[:, 0], ref.reset(seed=11 + index)[0])
        np.testing.assert_array_equal(obs[:, 1], ref.step(actions)[0])
        ref.close()
    assert not np.array_equal(firsts[0][1][0][0], firsts[1][1][0][0])


def test_discrete_actions_and_the_server_backend(cluster):
    """CartPole-v1 (Discrete(2): RLlib sends int64 choices) on a private env server per runner."""
    name = wheelgym.rllib.register("CartPole-v1")
    algo = small_ppo(name, {"backend": "server", "seed": 3}, runners=2, envs=4).build_algo()
    try:
        r = algo.train()
        assert r["env_runners"]["num_env_steps_sampled"] >= 2 * 4 * 32
        assert r["env_runners"]["num_episodes"] > 0  # a random CartPole policy falls within ~20 steps
        backends = algo.env_runner_group.foreach_env_runner(
            lambda runner: (runner.env.unwrapped.backend, runner.env.unwrapped.server_name is not None),
            local_env_runner=False,
        )
        assert backends == [("server", True)] * 2
    finally:
        algo.stop()


def test_a_bad_env_config_fails_the_build_and_ray_keeps_serving(cluster):
    name = wheelgym.rllib.register("LineFollow-v0")
    with pytest.raises(Exception):
        small_ppo(name, {"bogus": 1}, runners=1, envs=2).build_algo()
    # The cluster is fine: a good config builds and trains on it.
    algo = small_ppo(name, {}, runners=1, envs=2).build_algo()
    try:
        assert algo.train()["env_runners"]["num_env_steps_sampled"] >= 64
    finally:
        algo.stop()


def test_the_example_trains_evaluates_and_measures(cluster, tmp_path):
    spec = importlib.util.spec_from_file_location("train_rllib_ppo", REPO / "examples" / "train_rllib_ppo.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    small = ["--env", "CartPole-v1", "--runners", "2", "--envs-per-runner", "4", "--fragment", "32",
             "--minibatch", "64", "--epochs", "1", "--out", str(tmp_path)]
    report = example.main([*small, "--iterations", "2", "--eval-every", "2"])
    assert report["baseline_return"] is not None and report["evaluation"]["iteration"] == 2
    assert len(report["history"]) == 2 and report["throughput"]["sampling_total"] > 0
    assert (tmp_path / "rllib_ppo_CartPole-v1.json").exists()
    rows = example.main([*small, "--scaling", "--iterations", "1"])["scaling"]
    assert [r["runners"] for r in rows] == [1, 2]
    assert all(r["sampling_total"] > 0 and r["native_total"] > r["sampling_total"] for r in rows)
