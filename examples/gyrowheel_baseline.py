"""The Gyrowheel-v0 baseline over whole episodes: its metrics, and plots of one episode.

    .venv/bin/python examples/gyrowheel_baseline.py                 # 100 episodes, default robot
    .venv/bin/python examples/gyrowheel_baseline.py --config configs/gyrowheel_randomized.toml

Runs the env's ``baseline_actions`` (the β-loop of §5 above the corrected (5.6) bound, a yaw-rate
loop through the β reference and a speed loop through the drive with the corrected (5.8) as
feed-forward) for one 20 s episode per env, prints how many stayed upright and how well they
tracked the commands, and writes ``--out`` (default ``out/gyrowheel_baseline.png``): env 0's
tilt, precession angle β, forward speed and yaw rate over its episode, with the commands.

On the default robot (measured on the 2-core development machine, ``--episodes 100``): every
episode stays upright for the whole 20 s; the figures are in the closing note and the README.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym


def run(episodes: int, seed: int, config: str | None):
    """One episode per env with the baseline; each env's episode info, its return, and env 0's
    trajectory (time, tilt, β, speed, yaw rate, commanded speed and yaw rate)."""
    venv = wheelgym.make_vec("Gyrowheel-v0", episodes, seed=seed, config=config, autoreset_mode="disabled")
    obs, _ = venv.reset(seed=seed)
    done = np.zeros(episodes, dtype=bool)
    returns = np.zeros(episodes)
    infos: list[dict | None] = [None] * episodes
    trace: list[tuple] = []
    t = 0.0
    dt = venv.control_period
    while not done.all():
        if not done[0]:
            s = venv.state()
            trace.append((t, s["tilt"][0], s["precession_angle"][0], s["speed"][0], s["heading_rate"][0], obs[0, 8], obs[0, 9]))
        obs, reward, term, trunc, info = venv.step(venv.baseline_actions())
        t += dt
        returns += np.where(done, 0.0, reward)
        ended = (term | trunc) & ~done
        for k in np.flatnonzero(ended):
            infos[k] = {name: v[k] for name, v in info["episode"].items()}
            infos[k]["end"] = "fell or stop" if term[k] else "time limit"
        done |= ended
        if ended.any():
            venv.reset(options={"reset_mask": done})
    venv.close()
    return infos, returns, np.array(trace)


def summary(infos: list[dict], returns: np.ndarray) -> str:
    def col(name: str) -> np.ndarray:
        return np.array([float(i[name]) for i in infos])

    up = np.array([i["end"] == "time limit" for i in infos])
    lines = [
        f"episodes {len(infos)}: upright for the whole episode {up.sum()} ({100 * up.mean():.0f} %), "
        f"time upright {col('time_upright').mean():.2f} s on average (min {col('time_upright').min():.2f})",
        f"speed error rms {col('speed_error_rms').mean():.3f} m/s (worst {col('speed_error_rms').max():.3f}), "
        f"yaw-rate error rms {col('yaw_rate_error_rms').mean():.3f} rad/s (worst {col('yaw_rate_error_rms').max():.3f})",
        f"largest tilt {col('max_tilt').mean():.3f} rad on average (worst {col('max_tilt').max():.3f}), "
        f"distance {col('distance').mean():.1f} m, energy {col('energy').mean():.0f} J, "
        f"return {returns.mean():.2f} (min {returns.min():.2f}, max {returns.max():.2f})",
    ]
    return "\n".join(lines)


def plot(path: Path, trace: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, tilt, beta, speed, yaw, v_cmd, r_cmd = trace.T
    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(t, tilt, color="tab:blue")
    axes[0].set_ylabel("tilt (rad)")
    axes[1].plot(t, beta, color="tab:purple")
    axes[1].set_ylabel("precession β (rad)")
    axes[2].plot(t, speed, color="tab:green", label="speed")
    axes[2].plot(t, v_cmd, color="k", ls="--", lw=1, label="command")
    axes[2].set_ylabel("speed (m/s)")
    axes[2].legend(loc="upper right", fontsize=8)
    axes[3].plot(t, yaw, color="tab:orange", label="yaw rate")
    axes[3].plot(t, r_cmd, color="k", ls="--", lw=1, label="command")
    axes[3].set_ylabel("yaw rate (rad/s)")
    axes[3].set_xlabel("time (s)")
    axes[3].legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Gyrowheel-v0 baseline: the β-loop of §5 with yaw-rate and speed loops")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=100, help="episodes, one per env (default 100)")
    p.add_argument("--seed", type=int, default=0, help="the batch's seed (default 0)")
    p.add_argument("--config", default=None, help="a scenario file (default: the proposed robot)")
    p.add_argument("--out", type=Path, default=Path("out/gyrowheel_baseline.png"))
    args = p.parse_args()
    infos, returns, trace = run(args.episodes, args.seed, args.config)
    print(summary(infos, returns))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plot(args.out, trace)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
