"""Tune the Snake pipeline's gains: the ruler law on the virtual ruler, and where to put it.

    .venv/bin/python examples/tune_snake_pipeline.py [--budget 96] [--out out/tune_snake]

The navigation pipeline of §4 (locator, dead reckoning, beacon estimates, Hermite spline,
virtual ruler, corrected ruler law (4.8)-(4.9)) has four gains: U0 (``base_voltage``), k1
(``gain``), k2 (``damping``) and the virtual ruler's distance h_B (``ruler_distance``). CMA-ES
tunes k1, k2 and h_B at the config's U0 on the randomized snakes (`configs/snake_randomized.toml`:
layouts, robot, locator drawn per env), each candidate scored by the competition's result
time (finish time plus penalties for touched beacons and missed gates, minimized; a run that
does not finish scores its whole episode) over 16 envs; then validated on 64 fresh ones.
The virtual ruler must stay ahead of the digest's critical h_B (§1.7) at the cruising speed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import wheelgym

CONFIG = "configs/snake_randomized.toml"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=96)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/tune_snake"))
    args = ap.parse_args()
    r = wheelgym.tune("Snake-v0", gains=["gain", "damping", "ruler_distance"], objective="result_time", maximize=False,
                      budget=args.budget, population=16, envs_per_candidate=16, config=CONFIG, seed=args.seed,
                      out=args.out)
    v = r.validation
    print(f"{'':<24} {'config':>10} {'tuned':>10}")
    for name in ("gain", "damping", "ruler_distance"):
        print(f"{name:<24} {r.default_gains[name]:>10.4g} {r.best_gains[name]:>10.4g}")
    for key in ("result_time", "finished", "gates_missed", "beacon_contacts", "penalty_time"):
        print(f"{key + ' (mean)':<24} {v['default'][key]:>10.3f} {v['tuned'][key]:>10.3f}")
    print(f"wrote {args.out}/ (tune.json, tune.csv, convergence.png, trajectories.png)")


if __name__ == "__main__":
    main()
