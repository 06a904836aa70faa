"""The env server, started as a real process: equality with in-process stepping, several
clients, asynchronous stepping, kill -9 of either side, bad requests, restart after a crash,
clean shutdown, and the SB3 and torchrl adapters over it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import gymnasium as gym
import numpy as np
import pytest

import wheelgym
from wheelgym import ActionError, ConfigError, ServerError, WheelgymError
from wheelgym.server import LocalServer, is_running, list_sessions

SHORT = {"task.time_limit": 0.4}


def our_shm_files() -> set[str]:
    prefix = f"wheelgym_{os.getuid()}_"
    return {f for f in os.listdir("/dev/shm") if f.startswith(prefix) and not f.endswith("global_mgmt")}


@pytest.fixture(scope="module")
def server():
    with LocalServer(name=f"pytest-{os.getpid()}", threads=2) as s:
        yield s


def pair(server, n=6, mode="same_step", **kw):
    a = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=11, autoreset_mode=mode, overrides=SHORT,
                          backend="server", server=server.name, **kw)
    b = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=11, autoreset_mode=mode, overrides=SHORT, num_threads=1)
    return a, b


def assert_same_infos(x, y):
    assert x.keys() == y.keys()
    for k in x:
        if isinstance(x[k], dict):
            assert_same_infos(x[k], y[k])
        elif x[k].dtype == object:
            for u, v in zip(x[k], y[k]):
                assert (u is None and v is None) or np.array_equal(u, v)
        else:
            assert np.array_equal(x[k], y[k]), k


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_server_equals_in_process_bit_for_bit(server, mode):
    a, b = pair(server, mode=mode)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert np.array_equal(oa, ob)
    ended = 0
    rng = np.random.default_rng(0)
    for _ in range(120):
        act = np.clip(b.baseline_actions() + rng.normal(0, 0.2, (6, 2)), -1, 1).astype(np.float32)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert_same_infos(ra[4], rb[4])
        ended += int("episode" in rb[4] or "final_info" in rb[4])
    assert ended > 0
    for k in a.state():
        assert np.array_equal(a.state()[k], b.state()[k])
    assert np.array_equal(a.params()["platform_mass"], b.params()["platform_mass"])
    np.testing.assert_array_equal(a.baseline_actions(), b.baseline_actions())
    a.close(), b.close()


def test_discrete_actions_in_one_call_on_the_server_equal_in_process(server):
    """CartPole-v1's int64 choices go through `ServerBatch.step_vector` as in-process through
    `Batch.step_vector`: the same arrays and episode infos bit for bit; a choice out of range
    is an ActionError with nothing sent, and the session goes on."""
    a = wheelgym.make_vec("CartPole-v1", 8, seed=4)
    b = wheelgym.make_vec("CartPole-v1", 8, seed=4, backend="server", server=server.name)
    a.reset(seed=4)
    b.reset(seed=4)
    rng = np.random.default_rng(2)
    ended = 0
    for t in range(150):
        act = rng.integers(0, 2, size=8, dtype=np.int64)
        if t == 40:
            bad = act.copy()
            bad[6] = 2
            with pytest.raises(ActionError, match=r"action for env 6: expected an integer in \[0, 1\]"):
                b.step(bad)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            assert x.dtype == y.dtype and np.array_equal(x, y)
        assert_same_infos(ra[4], rb[4])
        ended += bool(rb[4])
    assert ended > 5, ended
    a.close(), b.close()


def test_masked_reset_in_disabled_mode(server):
    a, b = pair(server, mode="disabled")
    a.reset(seed=1), b.reset(seed=1)
    act = np.zeros((6, 2), np.float32)
    for _ in range(3):
        a.step(act), b.step(act)
    mask = np.array([True, False, True, False, False, True])
    oa, _ = a.reset(options={"reset_mask": mask})
    ob, _ = b.reset(options={"reset_mask": mask})
    assert np.array_equal(oa, ob)
    a.close(), b.close()


def test_outputs_are_read_only_views_of_shared_memory(server):
    a, _ = pair(server)
    a.reset()
    obs, rew, term, trunc, _ = a.step(np.zeros((6, 2), np.float32))
    for arr in (obs, rew, term, trunc):
        assert not arr.flags.writeable and not arr.flags.owndata
        assert type(arr.base).__name__ == "SampleOwner" and arr.base.shared
    with pytest.raises(ValueError, match="read-only"):
        obs[0, 0] = 1.0
    # Holding many steps' outputs: beyond four held samples, replies are copied, not lost.
    kept = [a.step(np.zeros((6, 2), np.float32))[0] for _ in range(8)]
    assert a.native.held_samples <= 4
    assert not kept[-1].base.shared and kept[0].base.shared
    del kept
    a.close()


def test_gymnasium_make_vec_and_private_server():
    before = our_shm_files()
    venv = gym.make_vec("wheelgym/LineFollow-v0", num_envs=3, backend="server", server=None, seed=2)
    name = venv.unwrapped.server_name if hasattr(venv, "unwrapped") else venv.server_name
    assert is_running(name)
    venv.reset(seed=2)
    venv.step(np.zeros((3, 2), np.float32))
    venv.close()
    assert not is_running(name)
    assert our_shm_files() <= before


def test_bad_requests_are_refused_and_the_server_keeps_serving(server):
    with pytest.raises(ConfigError, match="robot.platform_mass"):
        wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=server.name, overrides={"robot.platform_mass": -1.0})
    with pytest.raises(ConfigError, match="unknown environment id"):
        wheelgym.make_vec("Nope-v0", num_envs=2, backend="server", server=server.name)
    with pytest.raises(ServerError, match="no wheelgym server named"):
        wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server="nobody-here")
    with pytest.raises(ConfigError, match="num_threads"):
        wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=server.name, num_threads=2)
    a, b = pair(server)
    a.reset(), b.reset()
    bad = np.zeros((6, 2), np.float32)
    bad[4, 1] = np.nan
    with pytest.raises(ActionError, match="env 4"):
        a.step(bad)
    with pytest.raises(ActionError, match="shape"):
        a.step(np.zeros((5, 2), np.float32))
    with pytest.raises(ActionError, match="float32"):
        a.step(np.zeros((6, 2), np.float64))
    # Nothing was stepped: the next step equals the in-process one.
    act = np.full((6, 2), 0.3, np.float32)
    assert np.array_equal(a.step(act)[0], b.step(act)[0])
    a.close(), b.close()
    with pytest.raises(WheelgymError, match="closed"):
        a.step(act)


def test_limits_are_enforced_with_reasons():
    with LocalServer(name=f"pytest-limits-{os.getpid()}", max_sessions=1, max_envs=10) as s:
        with pytest.raises(ConfigError, match="--max-envs"):
            wheelgym.make_vec("LineFollow-v0", num_envs=11, backend="server", server=s.name)
        one = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=s.name)
        with pytest.raises(ServerError, match="too many sessions"):
            wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=s.name)
        one.close()
        wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=s.name).close()


def test_per_client_and_memory_limits_leave_other_clients_served():
    """--max-sessions-per-client refuses a client's extra session while another client process
    still opens one; --max-memory refuses a session beyond the budget, saying what it needs and
    what the open sessions use; a client that sends and stops reading blocks nobody else."""
    with LocalServer(name=f"pytest-client-limits-{os.getpid()}", max_sessions_per_client=2, max_memory="48MiB") as s:
        mine = [wheelgym.make_vec("LineFollow-v0", num_envs=4, backend="server", server=s.name) for _ in range(2)]
        with pytest.raises(ServerError, match=r"per client \(--max-sessions-per-client\)"):
            wheelgym.make_vec("LineFollow-v0", num_envs=4, backend="server", server=s.name)
        other = textwrap.dedent(f"""
            import numpy as np, wheelgym
            v = wheelgym.make_vec("LineFollow-v0", num_envs=4, backend="server", server={s.name!r})
            v.reset(seed=0)
            v.step(np.zeros((4, 2), np.float32))
            print("served")
        """)
        out = subprocess.run([sys.executable, "-c", other], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "served" in out.stdout, out.stderr
        mine.pop().close()
        with pytest.raises(MemoryError, match=r"memory budget \(--max-memory 50\.3 MB\).*needs about .* use "):
            wheelgym.make_vec("LineFollow-v0", num_envs=60000, backend="server", server=s.name)
        # A client that sends and never reads its replies: the others are served meanwhile.
        stalled = wheelgym.make_vec("LineFollow-v0", num_envs=4, backend="server", server=s.name, batch_size=4)
        stalled.async_reset(seed=0)
        for _ in range(3):
            mine[0].reset(seed=1)
            mine[0].step(np.zeros((4, 2), np.float32))
        out = subprocess.run([sys.executable, "-c", other], capture_output=True, text=True, timeout=60)
        assert out.returncode == 0 and "served" in out.stdout, out.stderr
        stalled.close()
        mine[0].close()


def test_sizes_parse_as_the_binary_parses_them():
    import argparse

    from wheelgym.server import parse_size

    assert parse_size("4096") == 4096 and parse_size("8GiB") == 8 << 30 and parse_size("512MiB") == 512 << 20
    assert parse_size("2GB") == 2_000_000_000 and parse_size("1.5KiB") == 1536
    for bad in ["", "GiB", "8 GiBs", "0", "lots"]:
        with pytest.raises(argparse.ArgumentTypeError):
            parse_size(bad)


def test_async_send_recv_equals_sync(server):
    n, bs = 8, 4
    a = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=4, backend="server", server=server.name, batch_size=bs, overrides=SHORT)
    b = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=4, overrides=SHORT, num_threads=1)
    ob, _ = b.reset(seed=4)
    a.async_reset(seed=4)
    first = [a.recv() for _ in range(n // bs)]
    got = np.concatenate([r[0] for r in first])
    ids = np.concatenate([r[4]["env_id"] for r in first])
    assert np.array_equal(ids, np.arange(n)) and np.array_equal(got, ob)
    # Pipeline: the halves are stepped alternately, one in flight while the other is computed.
    for t in range(60):
        act = b.baseline_actions()
        rb = b.step(act)
        a.send(act[:bs], np.arange(bs))
        a.send(act[bs:], np.arange(bs, n))
        r0, r1 = a.recv(), a.recv()
        for k in range(4):
            assert np.array_equal(np.concatenate([r0[k], r1[k]]), rb[k]), (t, k)
    with pytest.raises(WheelgymError, match="in flight"):
        for _ in range(10):
            a.send(np.zeros((bs, 2), np.float32), np.arange(bs))
    a.close(), b.close()


@pytest.mark.parametrize("backend", ["inprocess", "server"])
def test_async_api_on_both_backends(server, backend):
    """The same asynchronous loop on either backend gives every env the trajectory of
    synchronous stepping."""
    n, bs = 6, 2
    kw = {"backend": "server", "server": server.name} if backend == "server" else {}
    a = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=8, batch_size=bs, autoreset_mode="same_step", overrides=SHORT, **kw)
    b = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=8, autoreset_mode="same_step", overrides=SHORT, num_threads=1)
    ob, _ = b.reset(seed=1)
    a.async_reset(seed=1)
    obs = np.zeros_like(ob)
    for _ in range(n // bs):
        o, r, te, tr, info = a.recv()
        obs[info["env_id"]] = o
        assert not r.any() and not te.any() and not tr.any()
    assert np.array_equal(obs, ob)
    for t in range(80):
        act = b.baseline_actions()
        rb = b.step(act)
        order = [np.array([4, 1]), np.array([0, 5]), np.array([3, 2])][t % 3 :] + [np.array([4, 1]), np.array([0, 5]), np.array([3, 2])][: t % 3]
        for ids in order:
            a.send(act[ids], ids)
        for ids in order:
            o, r, te, tr, info = a.recv()
            assert np.array_equal(info["env_id"], ids)
            assert np.array_equal(o, rb[0][ids]) and np.array_equal(r, rb[1][ids])
            assert np.array_equal(te, rb[2][ids]) and np.array_equal(tr, rb[3][ids])
            if "final_obs" in info:
                for k, i in enumerate(ids):
                    fo = rb[4]["final_obs"][i]
                    assert (info["final_obs"][k] is None) == (fo is None)
                    if fo is not None:
                        assert np.array_equal(info["final_obs"][k], fo)
    with pytest.raises(WheelgymError, match="no request in flight"):
        a.recv()
    with pytest.raises(ActionError, match="out of range"):
        a.send(np.zeros((1, 2), np.float32), [n])
    with pytest.raises(ActionError, match="shape"):
        a.send(np.zeros((3, 2), np.float32), [0, 1])
    with pytest.raises(ActionError, match="integers"):
        a.send(np.zeros((2, 2), np.float32), np.array([0.0, 1.0]))
    with pytest.raises(ActionError, match="twice"):
        a.send(np.zeros((2, 2), np.float32), [1, 1])
        a.recv()
    a.close(), b.close()


CLIENT = textwrap.dedent(
    """
    import sys, numpy as np, wheelgym
    v = wheelgym.make_vec("LineFollow-v0", num_envs=4, backend="server", server=sys.argv[1], seed=int(sys.argv[2]))
    v.reset()
    a = np.zeros((4, 2), np.float32)
    print("ready", flush=True)
    for _ in range(int(sys.argv[3])):
        v.step(a)
    print(float(v.state()["x"].sum()), flush=True)
    v.close()
    """
)


def test_several_client_processes_at_once(server):
    procs = [subprocess.Popen([sys.executable, "-c", CLIENT, server.name, str(i), "300"], stdout=subprocess.PIPE, text=True)
             for i in range(3)]
    outs = [p.communicate(timeout=60)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    xs = [float(o[-1]) for o in outs]
    # Each client's result equals the same run in-process.
    for i, x in enumerate(xs):
        v = wheelgym.make_vec("LineFollow-v0", num_envs=4, seed=i, num_threads=1)
        v.reset()
        for _ in range(300):
            v.step(np.zeros((4, 2), np.float32))
        assert float(v.state()["x"].sum()) == x
        v.close()


def test_killed_client_is_noticed_and_freed(server):
    other = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=server.name)
    other.reset()
    p = subprocess.Popen([sys.executable, "-c", CLIENT, server.name, "0", "100000000"], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.2)
    assert any(s["client_pid"] == p.pid for s in list_sessions(server.name))
    p.send_signal(signal.SIGKILL)
    p.wait()
    t0 = time.monotonic()
    while any(s["client_pid"] == p.pid for s in list_sessions(server.name)):
        assert time.monotonic() - t0 < 1.0, "the server did not free the dead client's session within 1 s"
        time.sleep(0.02)
    other.step(np.zeros((2, 2), np.float32))  # the other session keeps working
    other.close()


def test_killed_server_raises_server_error_within_a_second_and_restart_cleans_up():
    name = f"pytest-crash-{os.getpid()}"
    before = our_shm_files()
    s = LocalServer(name=name, threads=1)
    v = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=name)
    v.reset()
    v.step(np.zeros((2, 2), np.float32))
    s.process.send_signal(signal.SIGKILL)
    s.process.wait()
    t0 = time.monotonic()
    with pytest.raises(ServerError, match="died|shut down"):
        v.step(np.zeros((2, 2), np.float32))
    assert time.monotonic() - t0 < 1.0
    with pytest.raises(ServerError):
        v.step(np.zeros((2, 2), np.float32))
    assert our_shm_files() - before, "a killed server leaves its shared memory behind"
    v.close()
    # A new server of the same name removes the stale resources and serves.
    with LocalServer(name=name, threads=1) as s2:
        w = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=s2.name)
        w.reset()
        w.step(np.zeros((2, 2), np.float32))
        w.close()
    assert our_shm_files() <= before, f"left behind: {sorted(our_shm_files() - before)}"


def test_clean_shutdown_leaves_nothing():
    name = f"pytest-clean-{os.getpid()}"
    before = our_shm_files()
    with LocalServer(name=name, threads=1) as s:
        v = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=name)
        v.reset()
        s.stop()
        assert s.process.returncode == 0
        with pytest.raises(ServerError):
            v.step(np.zeros((2, 2), np.float32))
        v.close()
    assert our_shm_files() <= before, f"left behind: {sorted(our_shm_files() - before)}"


def test_shared_memory_is_owner_only(server):
    v = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=server.name)
    v.reset()
    files = our_shm_files()
    assert files
    for f in files:
        assert os.stat(f"/dev/shm/{f}").st_mode & 0o077 == 0, f
    v.close()


def test_sb3_and_torchrl_over_the_server(server):
    import torch
    import wheelgym.sb3
    import wheelgym.torchrl

    a = wheelgym.sb3.make_vec_env("LineFollow-v0", num_envs=3, seed=2, backend="server", server=server.name, overrides=SHORT)
    b = wheelgym.sb3.make_vec_env("LineFollow-v0", num_envs=3, seed=2, overrides=SHORT)
    assert np.array_equal(a.reset(), b.reset())
    for _ in range(60):
        act = b.env_method("baseline_action")
        act = np.stack(act).astype(np.float32)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:3], rb[:3]):
            assert np.array_equal(x, y)
        for ia, ib in zip(ra[3], rb[3]):
            assert ia.keys() == ib.keys()
            if "terminal_observation" in ia:
                assert np.array_equal(ia["terminal_observation"], ib["terminal_observation"])
    a.close(), b.close()
    ta = wheelgym.torchrl.make_env("LineFollow-v0", num_envs=3, seed=2, backend="server", server=server.name)
    tb = wheelgym.torchrl.make_env("LineFollow-v0", num_envs=3, seed=2)
    from torchrl.envs.utils import check_env_specs

    check_env_specs(ta)
    check_env_specs(tb)
    da, db = ta.reset(), tb.reset()
    assert torch.equal(da["observation"], db["observation"])
    for _ in range(20):
        act = tb.baseline_actions()
        da = ta.step(da.set("action", act.clone()))
        db = tb.step(db.set("action", act.clone()))
        assert torch.equal(da["next", "observation"], db["next", "observation"])
        assert torch.equal(da["next", "reward"], db["next", "reward"])
        da, db = da["next"].clone(), db["next"].clone()
    ta.close(), tb.close()


def test_render_and_readouts_over_the_server(server):
    a = wheelgym.make_vec("LineFollow-v0", num_envs=2, seed=1, backend="server", server=server.name, render_mode="rgb_array", render_size=96)
    b = wheelgym.make_vec("LineFollow-v0", num_envs=2, seed=1, render_mode="rgb_array", render_size=96)
    a.reset(), b.reset()
    assert a.native.scene_json(1) == b.native.scene_json(1)
    assert np.array_equal(a.render(), b.render())
    with pytest.raises(IndexError):
        a.native.scene_json(2)
    assert np.array_equal(a.metrics()["distance"], b.metrics()["distance"])
    a.close(), b.close()


def test_the_trainer_never_loads_the_pypi_iceoryx2_wheel(server):
    v = wheelgym.make_vec("LineFollow-v0", num_envs=2, backend="server", server=server.name)
    v.reset()
    assert not [m for m in sys.modules if m.split(".")[0] == "iceoryx2"]
    v.close()


def _wait_until_stopped(pid, timeout=5.0):
    """Block until every thread of ``pid`` is stopped: ``kill(SIGSTOP)`` returns before the
    target has stopped, and a server still running for those microseconds would answer."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        states = []
        for tid in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                states.append(f.read().rsplit(")", 1)[1].split()[0])
        if all(st in ("T", "t") for st in states):
            return
        time.sleep(0.001)
    raise AssertionError(f"server {pid} did not stop within {timeout} s: thread states {states}")


def test_ctrl_c_while_waiting_raises_keyboard_interrupt_and_the_env_goes_on():
    import threading

    with LocalServer(name=f"pytest-sigint-{os.getpid()}", threads=1) as s:
        a = wheelgym.make_vec("LineFollow-v0", num_envs=3, seed=5, backend="server", server=s.name)
        b = wheelgym.make_vec("LineFollow-v0", num_envs=3, seed=5, num_threads=1)
        a.reset(), b.reset()
        act = np.full((3, 2), 0.4, np.float32)
        s.process.send_signal(signal.SIGSTOP)  # a hung server: the step waits
        _wait_until_stopped(s.process.pid)
        try:
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
            t0 = time.monotonic()
            with pytest.raises(KeyboardInterrupt):
                a.step(act)
            assert time.monotonic() - t0 < 1.0
        finally:
            s.process.send_signal(signal.SIGCONT)
        # The interrupted step still ran on the server; its reply is discarded.
        b.step(act)
        ra, rb = a.step(act), b.step(act)
        for x, y in zip(ra[:4], rb[:4]):
            assert np.array_equal(x, y)
        a.close(), b.close()


@pytest.mark.parametrize("env_id", ["LineFollow-v0", "Gyrowheel-v0"])
def test_controllers_and_evaluate_over_the_server_equal_in_process(server, env_id):
    """Gains, controller actions and ``evaluate`` through the server equal in-process bit for
    bit: the gains and K staged in several requests, the episodes paged back (40 envs x 130
    episodes of 3 steps need two pages); bad gains are refused with nothing set, and the
    session goes on."""
    n, e = 40, 130
    over = {"task.time_limit": 0.03}
    a = wheelgym.make_vec(env_id, num_envs=n, seed=3, overrides=over, backend="server", server=server.name)
    b = wheelgym.make_vec(env_id, num_envs=n, seed=3, overrides=over, num_threads=1)
    assert a.controller == b.controller
    info = a.controller
    g = np.tile(info.defaults, (n, 1)) * (1.0 + 0.01 * np.arange(n))[:, None]
    for v in (a, b):
        v.set_gains(g)
    assert np.array_equal(a.gains(), b.gains()) and np.array_equal(a.gains(), g)
    bad = g.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ConfigError, match=f"gain \"{info.gains[1].name}\" of env 5 is NaN"):
        a.set_gains(bad)
    assert np.array_equal(a.gains(), g), "nothing was set"
    for v in (a, b):
        v.reset(seed=1)
    assert np.array_equal(a.baseline_actions(), b.baseline_actions())
    fb = info.feedback
    k = np.random.default_rng(0).normal(0.0, 0.2, (n, len(fb.input_names), len(fb.state_names)))
    assert np.array_equal(a.controller_actions("state_feedback", k, speed=0.3),
                          b.controller_actions("state_feedback", k, speed=0.3))
    runs = [dict(episodes=e, seed=5), dict(gains=info.defaults, episodes=3, seed=6, scenarios=8),
            dict(controller="state_feedback", gains=k, speed=0.3, episodes=2, seed=7)]
    for kw in runs:
        x, y = a.evaluate(**kw), b.evaluate(**kw)
        assert x.returns.shape == (n, kw["episodes"])
        assert np.array_equal(x.returns.view(np.uint32), y.returns.view(np.uint32)), kw
        assert np.array_equal(x.lengths, y.lengths) and (x.end_reasons == y.end_reasons).all()
        for name in x.metrics:
            assert np.array_equal(x.metrics[name].view(np.uint64), y.metrics[name].view(np.uint64)), (kw, name)
        assert x.env_steps == y.env_steps
    with pytest.raises(ConfigError, match="expected"):
        a.evaluate("state_feedback", np.zeros((n, 1, 1)))
    a.step(a.baseline_actions())  # the session goes on
    a.close()
    b.close()


def test_a_synchronous_call_cannot_overtake_pending_async_results(server):
    """With ``send``s waiting for their ``recv``, a read-out or a step over the server would
    take one of their replies for its own: it is refused, and once they are received the calls
    work again."""
    v = wheelgym.make_vec("LineFollow-v0", num_envs=4, backend="server", server=server.name, batch_size=2, seed=0)
    v.async_reset(seed=0)
    for call in (v.state, v.gains, v.baseline_actions, lambda: v.evaluate(), lambda: v.step(np.zeros((4, 2), np.float32))):
        with pytest.raises(WheelgymError, match="results of send\\(\\) are waiting"):
            call()
    v.recv(), v.recv()
    assert v.state()["x"].shape == (4,) and v.gains().shape == (4, 3)
    v.close()


def test_the_feedforward_program_comes_from_the_server_as_in_process(server):
    # §3's program actions computed by the server's batch equal the in-process ones bit for bit,
    # in pages (70,000 periods of 2 f32 exceed one 256 KiB reply), and a refusal is the same
    # ConfigError, after which the session steps on.
    from wheelgym import ConfigError, program

    kw = dict(num_envs=2, seed=3, overrides={"motor.model": "reduced", "start.speed": 1.0,
                                             "task.terminate_on_line_lost": False, "task.time_limit": 1000.0})
    a = wheelgym.make_vec("LineFollow-v0", backend="server", server=server.name, **kw)
    b = wheelgym.make_vec("LineFollow-v0", num_threads=1, **kw)
    a.reset(seed=3)
    b.reset(seed=3)
    pa, pb = program.feedforward(a, 1.0, 70_000, env=1), program.feedforward(b, 1.0, 70_000, env=1)
    assert pa.shape == (70_000, 2) and pa.dtype == np.float32
    assert np.array_equal(pa, pb)
    with pytest.raises(ConfigError, match="speed must be"):
        program.feedforward(a, 0.0, 10)
    with pytest.raises(ConfigError, match="out of range"):
        program.feedforward(a, 1.0, 10, env=2)
    oa = a.step(np.repeat(pa[:1], 2, axis=0))[0]
    ob = b.step(np.repeat(pb[:1], 2, axis=0))[0]
    assert np.array_equal(oa, ob)
    a.close()
    b.close()
