"""Env-steps per second of wheelgym beside what a user would otherwise write.

    .venv/bin/python benches/python/bench_throughput.py [--sizes 1 16 256 4096] [--seconds 1.0]
        [--out out/bench_throughput.png] [--json out/bench_throughput.json]

For each batch size N it times ``step()`` of

* ``wheelgym``: ``wheelgym.make_vec("LineFollow-v0", N)``, the Rust batch (all cores);
* ``numpy``: ``NumpyLineFollowVectorEnv(N)``, the same model vectorized with numpy in the manner
  of gymnasium's ``CartPoleVectorEnv`` (``numpy_line_follow.py``);
* ``python+SyncVectorEnv``: N ``PurePythonLineFollow`` envs in gymnasium's ``SyncVectorEnv``
  (``pure_python_line_follow.py``).

The three implement the same default LineFollow-v0 (model, ETDRK4 integrator and substeps,
ruler, encoders, reward, episode ends); ``test_faithful.py`` checks them step by step against
env-core. Actions come from the paper's ruler law evaluated in numpy on the observations,
outside the timed region, so the robots follow the line as in real use. It also reports the
Python overhead of one batched step at N = 1: the time of ``WheelgymVectorEnv.step`` against the
native ``Batch.step`` it calls, and against the env-core step alone (measured in Rust by the
criterion bench, given with ``--rust-step-ns``). Prints a table and saves a PNG of steps/s
against N.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import gymnasium as gym  # noqa: E402

import wheelgym  # noqa: E402
from numpy_line_follow import NumpyLineFollowVectorEnv  # noqa: E402
from pure_python_line_follow import PurePythonLineFollow  # noqa: E402

U0, K1, K2, HALF_TRACK, BATTERY = 12.0, 150.0, 1.0, 0.17, 24.0


def ruler_law(obs: np.ndarray) -> np.ndarray:
    """The corrected law (4.8)-(4.9) on observations [signal, detected, v_right, v_left]."""
    yaw = (obs[:, 2] - obs[:, 3]) / (2 * HALF_TRACK)
    steer = K1 * obs[:, 0] - K2 * yaw
    u = np.stack([U0 + steer, U0 - steer], axis=1)
    return np.clip(u / BATTERY, -1.0, 1.0).astype(np.float32)


def time_steps(venv, seconds: float, min_steps: int = 5) -> float:
    """Env-steps per second of ``venv.step`` over about ``seconds`` of stepping."""
    obs, _ = venv.reset(seed=0)
    obs = np.array(obs)
    for _ in range(3):  # warm-up
        obs = np.array(venv.step(ruler_law(obs))[0])
    spent, steps = 0.0, 0
    while spent < seconds or steps < min_steps:
        a = ruler_law(obs)
        t = time.perf_counter()
        out = venv.step(a)
        spent += time.perf_counter() - t
        obs = np.array(out[0])
        steps += 1
    return steps * venv.num_envs / spent


def per_call_us(fn, n: int) -> float:
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n * 1e6


def python_overhead(rust_step_ns: float | None) -> dict[str, float]:
    venv = wheelgym.make_vec("LineFollow-v0", 1)
    venv.reset(seed=0)
    a = np.full((1, 2), 0.5, dtype=np.float32)
    native = venv.native
    n = 50_000
    for _ in range(1000):
        venv.step(a)
    wrapper = min(per_call_us(lambda: venv.step(a), n) for _ in range(3))
    raw = min(per_call_us(lambda: native.step(a), n) for _ in range(3))
    out = {"wrapper_step_us": wrapper, "native_step_us": raw, "wrapper_overhead_us": wrapper - raw}
    if rust_step_ns is not None:
        out["rust_step_us"] = rust_step_ns / 1e3
        out["python_overhead_us"] = wrapper - rust_step_ns / 1e3
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256, 4096])
    ap.add_argument("--seconds", type=float, default=1.0, help="stepping time per measurement")
    ap.add_argument("--rust-step-ns", type=float, default=None, help="env-core's N=1 step from the criterion bench")
    ap.add_argument("--out", default="out/bench_throughput.png")
    ap.add_argument("--json", default="out/bench_throughput.json")
    args = ap.parse_args()

    rows = []
    for n in args.sizes:
        wg = time_steps(wheelgym.make_vec("LineFollow-v0", n), args.seconds)
        npv = time_steps(NumpyLineFollowVectorEnv(n), args.seconds)
        py = time_steps(gym.vector.SyncVectorEnv([PurePythonLineFollow for _ in range(n)]), args.seconds, min_steps=3)
        rows.append({"N": n, "wheelgym": wg, "numpy": npv, "python+SyncVectorEnv": py})
        print(f"N={n:5d}  wheelgym {wg:12,.0f}  numpy {npv:10,.0f}  python {py:9,.0f} env-steps/s", flush=True)
    overhead = python_overhead(args.rust_step_ns)

    print()
    print(f"{'N':>6} | {'wheelgym':>14} | {'numpy':>12} | {'python+Sync':>12} | {'vs numpy':>8} | {'vs python':>9}")
    print("-" * 76)
    for r in rows:
        print(
            f"{r['N']:>6} | {r['wheelgym']:>14,.0f} | {r['numpy']:>12,.0f} | {r['python+SyncVectorEnv']:>12,.0f} |"
            f" {r['wheelgym'] / r['numpy']:>7.1f}x | {r['wheelgym'] / r['python+SyncVectorEnv']:>8.1f}x"
        )
    print()
    print(f"N=1 batched step through the VectorEnv: {overhead['wrapper_step_us']:.2f} us; native Batch.step alone: "
          f"{overhead['native_step_us']:.2f} us (wrapper overhead {overhead['wrapper_overhead_us']:.2f} us)")
    if "python_overhead_us" in overhead:
        print(f"Python overhead over the env-core step ({overhead['rust_step_us']:.2f} us): {overhead['python_overhead_us']:.2f} us")

    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.json, "w") as f:
        json.dump({"rows": rows, "overhead": overhead, "cpus": os.cpu_count()}, f, indent=2)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    ns = [r["N"] for r in rows]
    for key, style in [("wheelgym", "o-"), ("numpy", "s--"), ("python+SyncVectorEnv", "^:")]:
        ax.plot(ns, [r[key] for r in rows], style, label=key)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("number of envs N")
    ax.set_ylabel("env-steps per second")
    ax.set_title(f"LineFollow-v0 step throughput ({os.cpu_count()} cores)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"plot: {args.out}, data: {args.json}")


if __name__ == "__main__":
    main()
