"""LQR from the linearization against the ruler law on LineFollow-v0.

    .venv/bin/python examples/lqr_vs_ruler_law.py [--speed 0.92] [--out out/lqr_vs_ruler_law.png]

* ``venv.linearize("straight", speed)``: the drive model (2.25) about steady straight motion
  (2.36), its along-line position left out; ``control.lqr`` on it gives a full-state feedback
  ``K`` (an oracle: it acts on the true lateral deviation, heading error, speed, yaw rate and
  currents, which the robot's ruler and encoders do not all measure);
* the corrected ruler law (4.8)-(4.9) with the config's gains, and with gains tuned as in
  ``examples/tune_ruler_law.py`` (``--k1``, ``--k2``);
* all three on the same 64 randomized robots (``configs/line_follow_randomized.toml``) at the
  same speed, in one batched closed-loop run each; then the default robot's deviation over
  time on the shipped oval (3 m straights, 1 m-radius arcs).

The LQR loop has no curvature feed-forward: on the oval's 1 m arcs it settles at the offset its
linear closed loop predicts for a constant curvature, printed beside the simulation's.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym

CONFIG = "configs/line_follow_randomized.toml"
STATES = ["y", "heading", "speed", "yaw_rate", "current_right", "current_left"]


def main() -> None:
    import control

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", type=float, default=None, help="m/s (default: the config's base voltage's speed)")
    ap.add_argument("--k1", type=float, default=586.0, help="tuned ruler-law gain (V/m)")
    ap.add_argument("--k2", type=float, default=3.23, help="tuned ruler-law damping (V s/rad)")
    ap.add_argument("--out", type=Path, default=Path("out/lqr_vs_ruler_law.png"))
    args = ap.parse_args()

    n = 64
    venv = wheelgym.make_vec("LineFollow-v0", n, config=CONFIG, overrides={"task.time_limit": 10.0}, seed=3)
    u0 = venv.controller.defaults[0]
    v = args.speed if args.speed is not None else u0 / venv.linearize("straight", speed=1.0)[0].u0[0]
    lm = venv.linearize("straight", speed=v)[0].select(STATES)
    q = np.diag([400.0, 10.0, 10.0, 0.1, 0.0, 0.0])
    k, _, poles = control.lqr(lm.to_statespace(), q, 0.01 * np.eye(2))
    print(f"LQR at {v:.3f} m/s: closed-loop poles {np.round(np.sort_complex(poles), 2)}")
    dist = np.zeros(len(STATES))
    dist[STATES.index("heading")] = -v / 1.0
    y_arc = -np.linalg.solve(lm.a - lm.b @ k, dist)[0]

    base = {"base_voltage": float(lm.u0[0])}
    runs = {
        "LQR (state feedback)": lambda: venv.evaluate("state_feedback", k, states=STATES, speed=v, seed=5),
        "ruler law, config's gains": lambda: venv.evaluate(gains=base, seed=5),
        f"ruler law, tuned (k1 = {args.k1:g}, k2 = {args.k2:g})": lambda: venv.evaluate(
            gains={**base, "gain": args.k1, "damping": args.k2}, seed=5),
    }
    print(f"\n{'controller':<38} {'mean |d| (mm)':>14} {'max |d| (mm)':>13} {'line lost':>10} {'energy (J)':>11}")
    for label, run in runs.items():
        e = run()
        print(f"{label:<38} {1e3 * e.metrics['mean_abs_deviation'].mean():>14.2f} "
              f"{1e3 * e.metrics['max_abs_deviation'].mean():>13.2f} {(e.end_reasons == 'line_lost').mean():>10.1%} "
              f"{e.metrics['energy'].mean():>11.2f}")
    venv.close()
    print(f"\nLQR's steady offset on the 1 m arcs, linear prediction: {1e3 * abs(y_arc):.1f} mm")

    # The default robot on the shipped oval: its deviation over time (the full observations
    # carry it).
    over = {"task.time_limit": 10.0, "observation.mode": "full"}
    traces = {}
    for label in runs:
        one = wheelgym.make_vec("LineFollow-v0", 1, overrides=over, seed=3)
        j = one.observation_names.index("lateral_deviation")
        if label.startswith("LQR"):
            act = lambda: one.controller_actions("state_feedback", k, states=STATES, speed=v)  # noqa: E731
        else:
            g = {**base} if "config" in label else {**base, "gain": args.k1, "damping": args.k2}
            one.set_gains(g)
            act = one.baseline_actions
        obs, _ = one.reset(seed=5)
        d = []
        for _ in range(one.max_episode_steps):
            obs, _, term, trunc, _ = one.step(act())
            if term[0] or trunc[0]:
                break
            d.append(obs[0, j])
        traces[label] = np.array(d)
        one.close()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.8), dpi=110)
    dt = 0.01
    for label, d in traces.items():
        ax.plot(np.arange(1, len(d) + 1) * dt, 1e3 * d, lw=1, label=label)
    ax.axhline(-1e3 * abs(y_arc), color="k", ls=":", lw=1, label="LQR: linear offset on a 1 m arc")
    ax.axhline(1e3 * abs(y_arc), color="k", ls=":", lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("lateral deviation (mm)")
    ax.set_title("LineFollow-v0 on the oval: LQR from the linearization vs the ruler law")
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
