"""Tune the gyrowheel's β-loop from gains that cannot balance it, and show the tuned k5 above
the corrected (5.6) bound on the loop's stability map.

    .venv/bin/python examples/tune_gyrowheel_beta_loop.py [--budget 96] [--out out/tune_gyrowheel]

Starts from k4 = 0.5 N m s/rad, k5 = 12 N m/rad, below the corrected (5.6) bound (32.2 N m/rad
at rest for the shipped robot): every randomized gyrowheel falls. CMA-ES tunes k4 and k5 on
the randomized scenario (`configs/gyrowheel_randomized.toml`: robot, motors, IMU and commands
drawn per env), each candidate scored by the mean return of 16 envs over 6 s episodes, 12
generations of 8 candidates. Then the candidates and the result go onto the k4 x k5 stability
map of the shipped robot at rest (simulation and sampled linear loop, ``wheelgym.stability_map``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym

CONFIG = "configs/gyrowheel_randomized.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=96)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/tune_gyrowheel"))
    args = ap.parse_args()

    start = {"k4": 0.5, "k5": 12.0}
    r = wheelgym.tune("Gyrowheel-v0", gains=["k4", "k5"], start=start, budget=args.budget, population=8,
                      envs_per_candidate=16, config=CONFIG, overrides={"task.time_limit": 6.0}, seed=args.seed,
                      out=args.out)
    m = wheelgym.stability_map("Gyrowheel-v0", x=("k5", np.linspace(2.0, 150.0, 38)), y=("k4", np.linspace(0.05, 8.0, 33)),
                               envs_per_point=2)
    bound = next(c["x"][0] for label, c in m.theory.items() if label.startswith("corrected"))
    print(f"start  k4 = {start['k4']:.3f}, k5 = {start['k5']:.2f}")
    print(f"tuned  k4 = {r.best_gains['k4']:.3f}, k5 = {r.best_gains['k5']:.2f}  (corrected (5.6) bound {bound:.2f})")
    print(f"validation on {r.validation['envs']} fresh envs: upright to the end "
          f"{r.validation['tuned'].get('ended_time_limit', 0.0):.0%} tuned, "
          f"{r.validation['default'].get('ended_time_limit', 0.0):.0%} with the config's gains")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5), dpi=110)
    ax.pcolormesh(m.x_values, m.y_values, m.simulated, shading="nearest", cmap="RdYlGn", vmin=0, vmax=1, alpha=0.55)
    ax.contour(m.x_values, m.y_values, m.linear_sampled, levels=[0.0], colors="tab:blue", linewidths=1.2)
    for label, c in m.theory.items():
        ax.plot(c["x"], c["y"], "k-" if label.startswith("corrected") else "r--", lw=1.5, label=label)
    h = r.history
    ax.scatter([c["gains"]["k5"] for c in h], [c["gains"]["k4"] for c in h], c=[c["generation"] for c in h],
               cmap="viridis", s=14, label="candidates (colour: generation)")
    ax.scatter([start["k5"]], [start["k4"]], marker="s", color="tab:red", s=60, label="start", zorder=4)
    ax.scatter([r.best_gains["k5"]], [r.best_gains["k4"]], marker="*", color="k", s=160, label="tuned", zorder=4)
    ax.plot([], [], color="tab:blue", label="sampled linear loop: stability edge")
    ax.set_xlim(m.x_values.min(), m.x_values.max())
    ax.set_ylim(m.y_values.min(), m.y_values.max())
    ax.set_xlabel("k5 (N m/rad)")
    ax.set_ylabel("k4 (N m s/rad)")
    ax.set_title("Gyrowheel-v0: CMA-ES on the β-loop over the stability map (green: simulation keeps it up)")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "search_on_map.png")
    print(f"wrote {args.out}/ (tune.json, tune.csv, convergence.png, trajectories.png, search_on_map.png)")


if __name__ == "__main__":
    main()
