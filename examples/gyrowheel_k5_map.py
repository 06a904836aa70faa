"""Where the gyrowheel's β-loop balances: the k4 × k5 stability map from the linearization,
beside the nonlinear simulation and the corrected (5.6).

    .venv/bin/python examples/gyrowheel_k5_map.py [--speed 0.0] [--out out/gyrowheel_k5_map.png]

For the β-loop u = −(k4 β̇ + k5 β) of §5 on Gyrowheel-v0's shipped robot rolling at ``--speed``:

* from ``venv.linearize("upright", speed)``, the lateral block (ψ̇, θ, θ̇, β̇, β) of the
  nonlinear model's linearization (the corrected (5.5)), closed by the loop, continuous and
  sampled at the env's 10 ms control period (zero-order hold, as the env holds its actions): a
  gain pair is stable when every eigenvalue but the first integral's λ = 0 decays;
* the corrected second condition of (5.6), k5 > c2H²/((H+g12)(H+g21) − a11c2), and the printed
  one without ``− a11c2``;
* the nonlinear simulation: Gyrowheel-v0 driven by its baseline with those gains
  (``baseline.k4``, ``baseline.k5``), commanded to hold the speed and run straight, 8 envs
  per gain pair for 10 s: stable when every env stays up.

Prints the bounds and the table of the simulated pairs, and writes the map.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym

LATERAL = ["heading_rate", "tilt", "tilt_rate", "precession_rate", "precession_angle"]


def lateral_model(speed: float):
    venv = wheelgym.make_vec("Gyrowheel-v0", 1)
    venv.reset(seed=0)
    (m,) = venv.linearize("upright", speed=speed)
    params = {k: float(v[0]) for k, v in venv.params().items()}
    venv.close()
    return m.select(LATERAL, ["precession_torque"]), params


def abscissa(a: np.ndarray, b: np.ndarray, k4: float, k5: float, dt: float | None) -> float:
    """The largest growth rate (1/s) of the closed loop but the first integral's zero root."""
    k = np.array([[0.0, 0.0, 0.0, k4, k5]])
    if dt is None:
        ev = np.linalg.eigvals(a - b @ k)
        return max(z.real for z in ev if abs(z) > 1e-7)
    from scipy.linalg import expm

    big = np.zeros((6, 6))
    big[:5, :5], big[:5, 5:] = a, b
    e = expm(big * dt)
    ev = np.linalg.eigvals(e[:5, :5] - e[:5, 5:] @ k)
    return max(np.log(abs(z)) / dt for z in ev if abs(z - 1.0) > 1e-9)


def simulate(speed: float, k4: float, k5: float, envs: int = 8, seconds: float = 10.0) -> int:
    """How many of ``envs`` stay up for ``seconds`` under the baseline with these gains."""
    over = {
        "baseline.k4": k4,
        "baseline.k5": k5,
        "command.speed_min": speed,
        "command.speed_max": speed,
        "command.yaw_rate_max": 0.0,
        "start.speed": speed,
        "task.time_limit": seconds,
    }
    venv = wheelgym.make_vec("Gyrowheel-v0", envs, overrides=over, seed=1, autoreset_mode="disabled")
    venv.reset(seed=1)
    up = np.zeros(envs, dtype=bool)
    done = np.zeros(envs, dtype=bool)
    while not done.all():
        _, _, term, trunc, _ = venv.step(venv.baseline_actions())
        ended = (term | trunc) & ~done
        up |= trunc & ended
        done |= ended
        if (term | trunc).any():
            # Under autoreset "disabled" an ended env waits for a reset; its next episodes are
            # not counted.
            venv.reset(options={"reset_mask": term | trunc})
    venv.close()
    return int(up.sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", type=float, default=0.0, help="forward speed (m/s, default 0)")
    ap.add_argument("--out", type=Path, default=Path("out/gyrowheel_k5_map.png"))
    args = ap.parse_args()

    lat, p = lateral_model(args.speed)
    a, b, dt = lat.a, lat.b, lat.dt
    omega = args.speed / p["wheel_radius"]
    # (5.3)'s coefficients from the linearization itself: a11 ψ̈ = (H + g12) θ̇ + H β̇.
    h, a11, c2 = p["H"], p["a11"], p["c2"]
    g12 = a[0, 2] * a11 - h
    g21 = -a[2, 0] * p["a22"]
    margin = (h + g12) * (h + g21) - a11 * c2
    bound, printed = c2 * h * h / margin, c2 * h * h / ((h + g12) * (h + g21))
    print(f"Gyrowheel-v0 at {args.speed} m/s (wheel spin {omega:.2f} rad/s): H = {h:.4f} N m s")
    print(f"  corrected (5.6) bound k5 > {bound:.4f} N m/rad; printed {printed:.4f}; first condition margin {margin:.4f}")

    k4s = np.linspace(0.05, 4.0, 80)
    k5s = np.linspace(10.0, 80.0, 141)
    cont = np.array([[abscissa(a, b, k4, k5, None) for k5 in k5s] for k4 in k4s])
    disc = np.array([[abscissa(a, b, k4, k5, dt) for k5 in k5s] for k4 in k4s])

    sim_k4 = [0.5, 2.0, 3.5]
    sim_k5 = [0.9 * bound, 0.97 * bound, 1.03 * bound, 1.2 * bound, 1.6 * bound, 2.2 * bound]
    rows = []
    for k4 in sim_k4:
        for k5 in sim_k5:
            rows.append((k4, k5, simulate(args.speed, k4, k5), abscissa(a, b, k4, k5, dt)))
    print(f"  {'k4':>5} {'k5':>8} | up (of 8, 10 s) | sampled linear growth rate (1/s)")
    for k4, k5, up, rate in rows:
        print(f"  {k4:5.2f} {k5:8.3f} | {up:>15} | {rate:+.3f}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.contourf(k5s, k4s, (cont < 0).astype(float), levels=[0.5, 1.5], colors=["#cfe8cf"])
    ax.contour(k5s, k4s, disc, levels=[0.0], colors="tab:blue", linewidths=1.5)
    ax.axvline(bound, color="tab:green", lw=2, label=f"corrected (5.6): k5 = {bound:.2f}")
    ax.axvline(printed, color="tab:red", lw=1.5, ls="--", label=f"printed (5.6): k5 = {printed:.2f}")
    ax.plot([], [], color="tab:blue", label="sampled at 10 ms: stability edge")
    ax.fill_between([], [], color="#cfe8cf", label="continuous linear loop stable")
    for k4, k5, up, _ in rows:
        ax.scatter(k5, k4, marker="o" if up == 8 else "x", color="k" if up == 8 else "tab:red", zorder=3)
    ax.scatter([], [], marker="o", color="k", label="simulation: all up")
    ax.scatter([], [], marker="x", color="tab:red", label="simulation: falls")
    ax.set_xlabel("k5 (N m/rad)")
    ax.set_ylabel("k4 (N m s/rad)")
    ax.set_title(f"Gyrowheel-v0 β-loop u = −(k4 β̇ + k5 β) at {args.speed} m/s")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
