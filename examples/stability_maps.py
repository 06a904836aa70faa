"""Stability maps of the paper's controllers, simulated beside the linearization and the
paper's boundary (``wheelgym.stability_map``).

    .venv/bin/python examples/stability_maps.py [--out out/stability_maps] [--envs 4]

* LineFollow-v0, the corrected ruler law (4.8)-(4.9): ruler distance h x speed on a straight
  line from 2 cm off it, against the digest's critical h_B = J V0/(m1 a V0 + kΩ + 2 k2 g)
  (§1.7): the loop is stable above the curve, whatever k1;
* Gyrowheel-v0, the β-loop u = -(k4 β' + k5 β) of (5.4): k4 x k5 at rest, against the
  corrected (5.6) bound on k5 and the printed one; sampled at the 10 ms control period the
  loop also needs k4 inside a window (too much rate gain excites the nutation, and the
  simulated wheel then hangs on in a saturated limit cycle, counted as unstable);
* Gyrowheel-v0: k5 x speed at k4 = 2, the bound falling with the speed.

Each map's simulation is one batched closed-loop run per config value (the speed and the gains
vary inside the batch); prints how often the simulation and the sampled linear loop agree.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/stability_maps"))
    ap.add_argument("--envs", type=int, default=4, help="envs per grid point")
    args = ap.parse_args()
    maps = {
        "ruler_law_h_x_speed": dict(env_id="LineFollow-v0", x=("speed", np.linspace(0.2, 2.0, 19)),
                                    y=("ruler[0].distance", np.linspace(0.004, 0.14, 35))),
        "beta_loop_k4_x_k5": dict(env_id="Gyrowheel-v0", x=("k5", np.linspace(10.0, 80.0, 36)),
                                  y=("k4", np.linspace(0.1, 4.0, 27))),
        "beta_loop_k5_x_speed": dict(env_id="Gyrowheel-v0", x=("speed", np.linspace(0.0, 1.5, 7)),
                                     y=("k5", np.linspace(10.0, 50.0, 21))),
    }
    for name, kw in maps.items():
        m = wheelgym.stability_map(**kw, envs_per_point=args.envs, out=args.out / name)
        kept = (m.simulated == 1.0).mean()
        print(f"{name}: {m.simulated.size} points x {args.envs} envs, {kept:.0%} kept in simulation, "
              f"agreement with the sampled linear loop {m.agreement():.1%}; theory: {', '.join(m.theory) or '-'}")
    print(f"wrote {args.out}/*/stability_map.png")


if __name__ == "__main__":
    main()
