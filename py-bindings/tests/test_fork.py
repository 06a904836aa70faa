"""A process that imported wheelgym and stepped on a thread pool can fork, and the child can
step (its batches rebuild their pools instead of waiting on threads that do not exist)."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time

import numpy as np

import wheelgym


def _step_some(venv: wheelgym.WheelgymVectorEnv) -> float:
    total = 0.0
    for _ in range(20):
        total += float(venv.step(venv.baseline_actions())[1].sum())
    return total


def _wait(pid: int, timeout: float) -> int:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status)
        time.sleep(0.02)
    os.kill(pid, signal.SIGKILL)
    os.waitpid(pid, 0)
    raise AssertionError(f"the forked child did not finish within {timeout} s (deadlock)")


def test_os_fork_child_steps_and_matches_the_parent():
    venv = wheelgym.make_vec("LineFollow-v0", 512, num_threads=2, seed=1)
    venv.reset(seed=1)
    _step_some(venv)
    assert venv.num_threads == 2
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child
        try:
            total = _step_some(venv)
            fresh = wheelgym.make_vec("LineFollow-v0", 256, num_threads=2)
            fresh.reset(seed=0)
            _step_some(fresh)
            os.write(write, repr(total).encode())
            os._exit(0)
        except BaseException:  # noqa: BLE001 - reported through the exit code
            os._exit(3)
    os.close(write)
    assert _wait(pid, 30.0) == 0
    child_total = float(os.read(read, 100).decode())
    os.close(read)
    # The parent, continuing from the same state, gets the same numbers as the child.
    assert _step_some(venv) == child_total


def _child(queue) -> None:
    venv = wheelgym.make_vec("LineFollow-v0", 256, num_threads=2)
    venv.reset(seed=0)
    queue.put(float(_step_some(venv)))


def test_multiprocessing_fork_context():
    venv = wheelgym.make_vec("LineFollow-v0", 256, num_threads=2)
    venv.reset(seed=0)
    expected = _step_some(venv)
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs = [ctx.Process(target=_child, args=(queue,)) for _ in range(2)]
    for p in procs:
        p.start()
    results = [queue.get(timeout=30) for _ in procs]
    for p in procs:
        p.join(timeout=30)
        assert p.exitcode == 0
    assert np.allclose(results, expected)
