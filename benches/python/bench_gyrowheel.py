"""Env-steps per second of Gyrowheel-v0 through Python.

    .venv/bin/python benches/python/bench_gyrowheel.py [--sizes 1 64 1024 4096] [--threads 1 2]
        [--seconds 2.0] [--json out/bench_gyrowheel.json]

For each batch size N and stepping-thread count it times ``step()`` of
``wheelgym.make_vec("Gyrowheel-v0", N, num_threads=threads)`` (the default scenario: the
nonlinear model by RK4 at 5 substeps per 10 ms period, the IMU, encoders, commands), with the
actions of the env's own baseline (``venv.baseline_actions()``) computed outside the timed
region, so that the robots stay up and drive as in real use. The bare integration beside it is
measured in Rust: ``cargo bench -p wheelgym-benches --bench gyrowheel``. Prints a table with
the machine and writes the figures to JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform

import wheelgym
from bench_snake import time_steps  # the same timing: the baseline's actions outside the clock


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seconds", type=float, default=2.0, help="stepping time per measurement")
    ap.add_argument("--json", default="out/bench_gyrowheel.json")
    args = ap.parse_args()

    rows = []
    for threads in args.threads:
        for n in args.sizes:
            venv = wheelgym.make_vec("Gyrowheel-v0", n, num_threads=threads)
            rate = time_steps(venv, args.seconds)
            venv.close()
            rows.append({"N": n, "threads": threads, "gyrowheel": rate})
            print(f"threads={threads} N={n:5d}  Gyrowheel-v0 {rate:12,.0f} env-steps/s", flush=True)

    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, SIMD {wheelgym.simd_level()}"
    print()
    print(f"Gyrowheel-v0 env-steps/s through Python ({machine}):")
    print(f"{'N':>6} | {'threads':>7} | {'Gyrowheel-v0':>13}")
    print("-" * 32)
    for r in rows:
        print(f"{r['N']:>6} | {r['threads']:>7} | {r['gyrowheel']:>13,.0f}")
    os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
    with open(args.json, "w") as f:
        json.dump({"rows": rows, "machine": machine}, f, indent=2)
    print(f"data: {args.json}")


if __name__ == "__main__":
    main()
