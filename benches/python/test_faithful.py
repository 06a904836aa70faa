"""Faithfulness of the Python re-implementations of LineFollow-v0 against env-core.

A session fixture runs the Rust reference, ``benches/examples/dump_line_follow.rs``

    cargo run --release -p wheelgym-benches --example dump_line_follow -- OUT.csv [--scenario S]

for its two documented action sequences (``baseline``: 3000 steps of the built-in ruler law plus
a small dither, one whole episode ending in truncation; ``line_loss``: 1500 steps that drive off
the line again and again, so episodes terminate and autoreset). The tests replay the recorded
actions in

* ``PurePythonLineFollow`` inside ``gymnasium.vector.SyncVectorEnv`` (next-step autoreset), and
* ``NumpyLineFollowVectorEnv`` with 1 env and with 4 envs all given the same actions,

and check every step against Rust: the observations exactly (ruler cells and encoder counts;
at most 0.1 % of the steps may differ, and then by one cell or one pulse only, for crossings
within rounding of a cell edge), the rewards to 1e-6 (wheelgym returns them as float32), the
terminated/truncated flags exactly, and the physical state to 1e-9 relative (each component
against its largest magnitude over the run, so that values crossing zero are compared fairly).

Run from the repository root: ``python3 -m pytest benches/python/test_faithful.py``.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

from numpy_line_follow import NumpyLineFollowVectorEnv  # noqa: E402
from pure_python_line_follow import PurePythonLineFollow  # noqa: E402

OBS_NAMES = ["ruler0_signal", "ruler0_detected", "wheel_speed_right", "wheel_speed_left"]
STATE_NAMES = ["x", "y", "heading", "wheel_angle_right", "wheel_angle_left", "speed", "yaw_rate",
               "current_right", "current_left"]
SCENARIOS = ["baseline", "line_loss"]
CELL = 2 * 0.08 / 128  # ruler cell width (m)
PULSE_SPEED = np.pi / 1024 * 0.075 / 0.01  # one encoder pulse per period (m/s)


@pytest.fixture(scope="session")
def rust_runs(tmp_path_factory):
    """Runs the Rust example once per scenario; returns ``{scenario: {column: array}}``."""
    out_dir = tmp_path_factory.mktemp("rust_dump")
    env = dict(os.environ)
    env.setdefault("CARGO_BUILD_JOBS", "2")
    runs = {}
    for scenario in SCENARIOS:
        path = out_dir / f"{scenario}.csv"
        subprocess.run(
            ["cargo", "run", "--release", "-q", "-p", "wheelgym-benches", "--example", "dump_line_follow",
             "--", str(path), "--scenario", scenario],
            cwd=ROOT, env=env, check=True, timeout=3600,
        )
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        cols = {}
        for name in rows[0]:
            if name in ("action_right", "action_left"):
                # Row 0 (the reset) has no action; the values are exact float32s.
                cols[name] = np.array([np.float32(r[name]) if r[name] else np.nan for r in rows],
                                      dtype=np.float32)
            else:
                cols[name] = np.array([float(r[name]) for r in rows])
        runs[scenario] = cols
    return runs


def run_pure_python(actions: np.ndarray):
    """Replays ``actions`` (row 0 unused) in ``PurePythonLineFollow`` under ``SyncVectorEnv``."""
    envs = gym.vector.SyncVectorEnv([PurePythonLineFollow])
    n = len(actions)
    obs = np.zeros((n, 4), dtype=np.float32)
    rew, term, trunc = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)
    state = np.zeros((n, 9))
    o, _ = envs.reset(seed=0)
    obs[0], state[0] = o[0], envs.envs[0].drive_state
    for k in range(1, n):
        o, r, te, tr, _ = envs.step(actions[k][None, :])
        obs[k], rew[k], term[k], trunc[k] = o[0], r[0], te[0], tr[0]
        state[k] = envs.envs[0].drive_state
    envs.close()
    return obs, rew, term, trunc, state


def run_numpy(actions: np.ndarray, num_envs: int):
    """Replays ``actions`` in ``NumpyLineFollowVectorEnv``, every env getting the same action."""
    envs = NumpyLineFollowVectorEnv(num_envs)
    n = len(actions)
    obs = np.zeros((n, num_envs, 4), dtype=np.float32)
    rew = np.zeros((n, num_envs))
    term, trunc = np.zeros((n, num_envs), bool), np.zeros((n, num_envs), bool)
    state = np.zeros((n, num_envs, 9))
    obs[0], _ = envs.reset(seed=0)
    state[0] = envs.drive_state
    for k in range(1, n):
        obs[k], rew[k], term[k], trunc[k], _ = envs.step(np.tile(actions[k], (num_envs, 1)))
        state[k] = envs.drive_state
    return obs, rew, term, trunc, state


def check_against_rust(ref, obs, rew, term, trunc, state):
    n = len(ref["step"])
    assert obs.shape[0] == n
    # Observations: exact, but for a handful of near-edge ruler cells or encoder pulses.
    for j, name in enumerate(OBS_NAMES):
        want = ref[name].astype(np.float32)
        got = obs[:, j]
        differ = got != want
        assert differ.sum() <= max(1, n // 1000), f"{name}: {differ.sum()} of {n} steps differ"
        tol = {"ruler0_signal": CELL, "ruler0_detected": 0.0}.get(name, PULSE_SPEED)
        err = np.abs(got.astype(np.float64) - want)
        assert (err <= tol * 1.0001).all(), f"{name}: off by {err.max()} at step {int(err.argmax())}"
    # Rewards (float32 in wheelgym) and flags.
    rerr = np.abs(rew - ref["reward"])
    assert rerr.max() <= 1e-6, f"reward off by {rerr.max():.3g} at step {int(rerr.argmax())}"
    np.testing.assert_array_equal(term, ref["terminated"] == 1)
    np.testing.assert_array_equal(trunc, ref["truncated"] == 1)
    # The physical state.
    for j, name in enumerate(STATE_NAMES):
        want = ref[name]
        scale = max(np.abs(want).max(), 1e-300)
        rel = np.abs(state[:, j] - want) / scale
        assert rel.max() <= 1e-9, f"{name}: relative error {rel.max():.3g} at step {int(rel.argmax())}"


def test_the_runs_cover_what_they_claim(rust_runs):
    base, loss = rust_runs["baseline"], rust_runs["line_loss"]
    assert len(base["step"]) == 3001 and base["truncated"].sum() == 1 and base["truncated"][-1] == 1
    assert base["terminated"].sum() == 0
    assert base["ruler0_detected"].min() == 1.0
    assert loss["terminated"].sum() >= 5 and loss["truncated"].sum() == 0
    assert np.isnan(base["action_right"][0]) and np.abs(base["action_right"][1:]).max() <= 1.0


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_pure_python_matches_rust(rust_runs, scenario):
    ref = rust_runs[scenario]
    actions = np.stack([ref["action_right"], ref["action_left"]], axis=1)
    check_against_rust(ref, *run_pure_python(actions))


@pytest.mark.parametrize("num_envs", [1, 4])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_numpy_matches_rust(rust_runs, scenario, num_envs):
    ref = rust_runs[scenario]
    actions = np.stack([ref["action_right"], ref["action_left"]], axis=1)
    obs, rew, term, trunc, state = run_numpy(actions, num_envs)
    for i in range(num_envs):
        check_against_rust(ref, obs[:, i], rew[:, i], term[:, i], trunc[:, i], state[:, i])


def test_spaces_and_api():
    env = PurePythonLineFollow()
    vec = NumpyLineFollowVectorEnv(3)
    high = np.array([0.08, 1.0, 5.0, 5.0], dtype=np.float32)
    low = np.array([-0.08, 0.0, -5.0, -5.0], dtype=np.float32)
    for space in (env.observation_space, vec.single_observation_space):
        assert space.shape == (4,) and space.dtype == np.float32
        np.testing.assert_array_equal(space.low, low)
        np.testing.assert_array_equal(space.high, high)
    for space in (env.action_space, vec.single_action_space):
        assert space.shape == (2,) and space.dtype == np.float32
        assert (space.low == -1).all() and (space.high == 1).all()
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    obs, _ = vec.reset(seed=1)
    assert vec.observation_space.contains(obs)
    for bad in ([1.5, 0.0], [np.nan, 0.0]):
        with pytest.raises(ValueError):
            env.step(np.array(bad, dtype=np.float32))
        with pytest.raises(ValueError):
            vec.step(np.tile(np.array(bad, dtype=np.float32), (3, 1)))
    from gymnasium.utils.env_checker import check_env
    check_env(PurePythonLineFollow(), skip_render_check=True)
