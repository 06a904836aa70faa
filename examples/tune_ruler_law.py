"""Tune the corrected ruler law (4.8)-(4.9) on the randomized LineFollow-v0, and compare it with
the config's gains and the digest's §3.F example gains.

    .venv/bin/python examples/tune_ruler_law.py [--budget 160] [--out out/tune_ruler_law]

Robust tuning: k1 (``gain``) and k2 (``damping``) at the config's base voltage (12 V, about
1 m/s), each candidate scored on 16 randomized robots (drive parameters, sensors, start
offsets of `configs/line_follow_randomized.toml`) by their mean worst deviation from the line
(``max_abs_deviation``, minimized; an env that loses the line scores at least the ruler's
8 cm half length). CMA-ES, 10 generations of 16 candidates, each generation one batched
closed-loop run in Rust. Then the three gain sets run on the same 128 fresh robots.

Writes the tuning results (JSON, CSV, convergence and trajectory plots) and a comparison plot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym

CONFIG = "configs/line_follow_randomized.toml"
OVERRIDES = {"task.time_limit": 10.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=160)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/tune_ruler_law"))
    args = ap.parse_args()

    r = wheelgym.tune("LineFollow-v0", gains=["gain", "damping"], objective="max_abs_deviation", maximize=False,
                      budget=args.budget, population=16, envs_per_candidate=16, config=CONFIG, overrides=OVERRIDES,
                      seed=args.seed, out=args.out)
    sets = {
        "config (k1 = 150, k2 = 1)": r.default_gains,
        "digest §3.F (k1 = 20, k2 = 2)": {**r.default_gains, "gain": 20.0, "damping": 2.0},
        f"tuned (k1 = {r.best_gains['gain']:.0f}, k2 = {r.best_gains['damping']:.2f})": r.best_gains,
    }
    n = 128
    venv = wheelgym.make_vec("LineFollow-v0", n * len(sets), config=CONFIG, overrides=OVERRIDES, seed=7)
    names = venv.controller.gain_names
    g = np.repeat([[s[k] for k in names] for s in sets.values()], n, axis=0)
    e = venv.evaluate(gains=g, seed=7, scenarios=n)
    venv.close()
    print(f"\n{'gains':<34} {'mean |d| (mm)':>14} {'max |d| (mm)':>13} {'line lost':>10} {'return':>8}")
    rows = []
    for c, label in enumerate(sets):
        sl = slice(c * n, (c + 1) * n)
        mean_d = 1e3 * e.metrics["mean_abs_deviation"][sl].mean()
        max_d = 1e3 * e.metrics["max_abs_deviation"][sl].mean()
        lost = (e.end_reasons[sl] == "line_lost").mean()
        ret = e.returns[sl].mean()
        rows.append((label, mean_d, max_d, lost, ret))
        print(f"{label:<34} {mean_d:>14.2f} {max_d:>13.2f} {lost:>10.1%} {ret:>8.3f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), dpi=110)
    labels = [row[0] for row in rows]
    axes[0].barh(labels, [row[2] for row in rows], color=["tab:gray", "tab:red", "tab:green"])
    axes[0].set_xlabel("mean over 128 robots of the worst deviation (mm)")
    axes[1].barh(labels, [row[1] for row in rows], color=["tab:gray", "tab:red", "tab:green"])
    axes[1].set_xlabel("mean deviation (mm)")
    for ax in axes[1:]:
        ax.set_yticklabels([])
    fig.suptitle("LineFollow-v0, randomized robots: the ruler law's gains compared")
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "comparison.png")
    print(f"wrote {args.out}/ (tune.json, tune.csv, convergence.png, trajectories.png, comparison.png)")


if __name__ == "__main__":
    main()
