"""The paper's pipeline on Snake-v0: a picture of one run and its figures over many.

    python examples/snake_baseline.py                  # the default snake, 100 episodes
    python examples/snake_baseline.py --episodes 20 --config configs/snake_randomized.toml

The baseline (``venv.baseline_actions()``) is the on-board computer of §4: it maps the beacons
from their bearings on the 1.5 m straight run, plans the Hermite spline (4.4)-(4.5) through
them, dead-reckons with (4.13) and corrects its pose from the bearings by (4.19), and steers
with the ruler law (4.8)-(4.9) on the virtual ruler (4.6)-(4.7). It runs ``--episodes``
episodes at once (one per env of a batch seeded ``--seed``), prints the finish rate, contacts,
missed gates, result times and the estimator's position error over them, and draws env 0's
run to ``--out`` (default ``out/snake_baseline.png``): the field, the gates, the planned path,
the true path of the axle midpoint A and the path the robot believed it drove.

On the default snake (measured on the 2-core development machine, ``--episodes 100``): every
episode finishes (in 12.99-13.13 s) with no contact and no missed gate; the on-board estimate
is 1.55 cm from the truth on average (4.2 cm in the worst episode, 10.9 cm at worst).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import wheelgym
from wheelgym.render import scene_of


def run(episodes: int, seed: int, config: str | None):
    """One episode per env with the baseline; returns each env's episode info, env 0's true
    and estimated paths, and its scene at the end."""
    venv = wheelgym.make_vec("Snake-v0", episodes, seed=seed, config=config, autoreset_mode="disabled")
    venv.reset(seed=seed)
    done = np.zeros(episodes, dtype=bool)
    infos: list[dict | None] = [None] * episodes
    true_xy, est_xy, scene = [], [], None
    while not done.all():
        if not done[0]:
            s = venv.state()
            true_xy.append((s["x"][0], s["y"][0]))
            est_xy.append((s["estimated_x"][0], s["estimated_y"][0]))
        _, _, term, trunc, info = venv.step(venv.baseline_actions())
        ended = (term | trunc) & ~done
        for k in np.flatnonzero(ended):
            infos[k] = {name: v[k] for name, v in info["episode"].items()}
            if k == 0:
                scene = scene_of(venv.native, 0)
        done |= ended
        if ended.any():
            # Under autoreset "disabled" an ended env waits for a reset; its later episodes are
            # not counted.
            venv.reset(options={"reset_mask": done})
    venv.close()
    return infos, np.array(true_xy), np.array(est_xy), scene


def summary(infos: list[dict]) -> str:
    def col(name: str) -> np.ndarray:
        return np.array([float(i[name]) for i in infos])

    fin = col("finished") > 0
    lines = [
        f"episodes {len(infos)}: finished {fin.sum()} ({100 * fin.mean():.0f} %), "
        f"with contacts {(col('beacon_contacts') > 0).sum()} ({col('beacon_contacts').sum():.0f} contacts), "
        f"with missed gates {(col('gates_missed') > 0).sum()} ({col('gates_missed').sum():.0f} gates)",
    ]
    if fin.any():
        t = col("finish_time")[fin]
        r = col("result_time")[fin]
        lines.append(f"finish time {t.mean():.2f} s (min {t.min():.2f}, max {t.max():.2f}); result time {r.mean():.2f} s")
    e, m = col("mean_position_error"), col("max_position_error")
    lines.append(f"position error of the estimate: mean {100 * e.mean():.2f} cm (worst episode {100 * e.max():.2f} cm), "
                 f"largest {100 * m.max():.1f} cm")
    return "\n".join(lines)


def plot(path: Path, scene: dict, true_xy: np.ndarray, est_xy: np.ndarray, info: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(11, 4.5))
    shapes = scene["panels"][0]["shapes"]
    centres = {tuple(sh["centre"]) for sh in shapes if sh["kind"] == "circle"}
    for sh in shapes:
        kind = sh["kind"]
        if kind == "polyline" and len(sh["points"]) == 2:
            # A gate is the segment between two beacons' centres (the other segments are the
            # locator's rays).
            if not all(tuple(p) in centres for p in sh["points"]):
                continue
            pts = np.array(sh["points"])
            ax.plot(pts[:, 0], pts[:, 1], color="tab:green", lw=1.5, alpha=0.6)
        elif kind == "polyline":
            pts = np.array(sh["points"])
            ax.plot(pts[:, 0], pts[:, 1], color="0.6", lw=1, ls="--", label="planned path")
        elif kind == "circle":
            ax.add_patch(Circle(sh["centre"], sh["radius"], color="goldenrod", zorder=3))
    ax.plot(true_xy[:, 0], true_xy[:, 1], color="tab:blue", lw=1.5, label="true path of A")
    ax.plot(est_xy[:, 0], est_xy[:, 1], color="tab:red", lw=1, ls=":", label="estimated path (on-board)")
    ax.plot([], [], color="tab:green", lw=1.5, label="gates")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        f"Snake-v0 baseline: {'finished' if info['finished'] else 'did not finish'} in {float(info['finish_time']):.2f} s, "
        f"{int(info['beacon_contacts'])} contacts, {int(info['gates_missed'])} missed gates, "
        f"mean estimate error {100 * float(info['mean_position_error']):.1f} cm"
    )
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles))
    ax.legend(seen.values(), seen.keys(), loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=100, help="episodes, one per env (default 100)")
    p.add_argument("--seed", type=int, default=0, help="the batch's seed (default 0)")
    p.add_argument("--config", default=None, help="a scenario file (default: the default snake)")
    p.add_argument("--out", type=Path, default=Path("out/snake_baseline.png"))
    args = p.parse_args()
    infos, true_xy, est_xy, scene = run(args.episodes, args.seed, args.config)
    print(summary(infos))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plot(args.out, scene, true_xy, est_xy, infos[0])
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
