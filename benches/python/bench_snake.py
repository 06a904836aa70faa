"""Env-steps per second of Snake-v0 through Python.

    .venv/bin/python benches/python/bench_snake.py [--sizes 1 64 1024 4096] [--threads 1 2]
        [--seconds 2.0] [--json out/bench_snake.json]

For each batch size N and stepping-thread count it times ``step()`` of
``wheelgym.make_vec("Snake-v0", N, num_threads=threads)`` (the default scenario: six beacons,
the locator, the on-board computer, scoring), with the actions of the env's own baseline (the
paper's pipeline: ``venv.baseline_actions()``) computed outside the timed region, so that the
robots drive the snake as in real use and episodes end and autoreset along the way. Beside it,
LineFollow-v0 at the same N, for scale. The cost of the step's parts (integration, locator,
virtual ruler, the rest) is measured in Rust: ``cargo bench -p wheelgym-benches --bench snake``.
Prints a table and writes the figures to JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

import wheelgym


def time_steps(venv, seconds: float, min_steps: int = 5) -> float:
    """Env-steps per second of ``venv.step`` over about ``seconds`` of stepping."""
    venv.reset(seed=0)
    for _ in range(3):  # warm-up
        venv.step(venv.baseline_actions())
    spent, steps = 0.0, 0
    while spent < seconds or steps < min_steps:
        a = venv.baseline_actions()
        t = time.perf_counter()
        venv.step(a)
        spent += time.perf_counter() - t
        steps += 1
    return steps * venv.num_envs / spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--seconds", type=float, default=2.0, help="stepping time per measurement")
    ap.add_argument("--json", default="out/bench_snake.json")
    args = ap.parse_args()

    rows = []
    for threads in args.threads:
        for n in args.sizes:
            snake = wheelgym.make_vec("Snake-v0", n, num_threads=threads)
            s = time_steps(snake, args.seconds)
            snake.close()
            line = wheelgym.make_vec("LineFollow-v0", n, num_threads=threads)
            lf = time_steps(line, args.seconds)
            line.close()
            rows.append({"N": n, "threads": threads, "snake": s, "line_follow": lf})
            print(f"threads={threads} N={n:5d}  Snake-v0 {s:12,.0f}  LineFollow-v0 {lf:12,.0f} env-steps/s", flush=True)

    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, SIMD {wheelgym.simd_level()}"
    print()
    print(f"Snake-v0 env-steps/s through Python ({machine}):")
    print(f"{'N':>6} | {'threads':>7} | {'Snake-v0':>12} | {'LineFollow-v0':>13} | {'ratio':>6}")
    print("-" * 56)
    for r in rows:
        print(
            f"{r['N']:>6} | {r['threads']:>7} | {r['snake']:>12,.0f} | {r['line_follow']:>13,.0f} |"
            f" {r['snake'] / r['line_follow']:>6.2f}"
        )
    os.makedirs(os.path.dirname(args.json) or ".", exist_ok=True)
    with open(args.json, "w") as f:
        json.dump({"rows": rows, "machine": machine}, f, indent=2)
    print(f"data: {args.json}")


if __name__ == "__main__":
    np.seterr(all="raise")
    main()
