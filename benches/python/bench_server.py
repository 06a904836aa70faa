"""The env server against in-process stepping, from Python.

* Round trip of one step at N = 1 (median and p99, µs): ``venv.step`` through the server.
* Env-steps/s at N = 1, 256, 4096 in-process and through the server, synchronous.
* Asynchronous against synchronous when the trainer's "policy" takes as long as a step:
  sync steps all N envs then computes; async (``batch_size = N/2``) computes the actions of
  one half while the server steps the other.

Run: ``.venv/bin/python benches/python/bench_server.py [--seconds S] [--threads T]``. It starts
its own server (``python -m wheelgym.server``) and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import wheelgym
from wheelgym.server import LocalServer


def busy(seconds: float) -> None:
    """A stand-in for a policy's forward pass: the CPU is busy for ``seconds``."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def rate_sync(venv, n: int, seconds: float, policy_s: float = 0.0) -> float:
    venv.reset(seed=0)
    act = np.zeros((n, 2), np.float32)
    for _ in range(20):
        venv.step(act)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        venv.step(act)
        if policy_s:
            busy(policy_s)
        steps += 1
    return steps * n / (time.perf_counter() - t0)


def rate_async(venv, n: int, seconds: float, policy_s: float) -> float:
    half = n // 2
    ids = [np.arange(half), np.arange(half, n)]
    act = np.zeros((half, 2), np.float32)
    venv.async_reset(seed=0)
    venv.recv(), venv.recv()
    venv.send(act, ids[0])
    venv.send(act, ids[1])
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, _, _, info = venv.recv()
        busy(policy_s / 2)  # the policy for this half
        venv.send(act, info["env_id"])
        steps += 1
    venv.recv(), venv.recv()
    return steps * half / (time.perf_counter() - t0)


def round_trip(venv, count: int = 20000) -> tuple[float, float]:
    venv.reset(seed=0)
    act = np.zeros((1, 2), np.float32)
    ts = np.empty(count)
    for i in range(count):
        t = time.perf_counter()
        venv.step(act)
        ts[i] = time.perf_counter() - t
    ts = ts[count // 10 :] * 1e6
    return float(np.median(ts)), float(np.percentile(ts, 99))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=2.0, help="seconds per measurement (default 2)")
    p.add_argument("--threads", type=int, default=2, help="stepping threads, both backends (default 2)")
    args = p.parse_args()
    with LocalServer(threads=args.threads) as srv:
        s1 = wheelgym.make_vec("LineFollow-v0", num_envs=1, backend="server", server=srv.name)
        med, p99 = round_trip(s1)
        s1.close()
        i1 = wheelgym.make_vec("LineFollow-v0", num_envs=1, num_threads=args.threads)
        imed, ip99 = round_trip(i1)
        i1.close()
        print(f"round trip of a step at N = 1: server median {med:.1f} µs, p99 {p99:.1f} µs "
              f"(in-process median {imed:.1f} µs, p99 {ip99:.1f} µs)\n")
        print("| N | in-process env-steps/s | server sync | server / in-process |")
        print("|---:|---:|---:|---:|")
        for n in (1, 256, 4096):
            i = wheelgym.make_vec("LineFollow-v0", num_envs=n, num_threads=args.threads)
            s = wheelgym.make_vec("LineFollow-v0", num_envs=n, backend="server", server=srv.name)
            ri = rate_sync(i, n, args.seconds)
            rs = rate_sync(s, n, args.seconds)
            print(f"| {n} | {ri:,.0f} | {rs:,.0f} | {rs / ri:.0%} |")
            i.close(), s.close()
    # The trainer's policy needs a core of its own to overlap with the server's stepping: the
    # server gets the other cores.
    cores = os.cpu_count() or 2
    server_threads = max(1, cores - 1)
    with LocalServer(threads=server_threads) as srv:
        print(f"\nWith a policy that takes as long as a step (busy CPU in the trainer; server on {server_threads} "
              f"of {cores} cores):\n")
        print("| N | step = policy time | server sync env-steps/s | server async (batch_size N/2) | async / sync |")
        print("|---:|---:|---:|---:|---:|")
        for n in (256, 4096):
            s = wheelgym.make_vec("LineFollow-v0", num_envs=n, backend="server", server=srv.name)
            policy = n / rate_sync(s, n, args.seconds / 2)
            rs = rate_sync(s, n, args.seconds, policy)
            s.close()
            a = wheelgym.make_vec("LineFollow-v0", num_envs=n, backend="server", server=srv.name, batch_size=n // 2)
            ra = rate_async(a, n, args.seconds, policy)
            a.close()
            print(f"| {n} | {policy * 1e6:.0f} µs | {rs:,.0f} | {ra:,.0f} | {ra / rs:.2f}× |")


if __name__ == "__main__":
    main()
