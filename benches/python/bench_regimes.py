"""Env-steps/s of wheelgym's environments under the action regimes training sees, per SIMD level.

    .venv/bin/python benches/python/bench_regimes.py [--envs LineFollow-v0 Snake-v0 Gyrowheel-v0]
        [--sizes 1 16 256 4096] [--threads 1 2] [--simd all] [--rounds 4] [--seconds 0.25]
        [--out out/bench_regimes]

For each environment, batch size N and thread count it steps three batches made by
``wheelgym.make_vec(env, N, num_threads=T)``, one per regime:

* ``baseline``: the env's paper controller (``venv.baseline_actions()``), robots doing the task;
* ``random``: uniform random actions over the action space, drawn by numpy before each step
  as ``action_space.sample()`` draws them (``Generator.uniform(low, high)``, float32), what an
  untrained policy and exploration give;
* ``random_pre``: the same draws made before the run (a pool of 64 batches cycled), so that no
  numpy work runs between steps: the step's own cost under random actions. At small N the
  two part: the step that follows numpy's sampler runs on caches and branch predictors that
  the sampler has just used, ~1 µs more per step;
* ``constant``: the action space's midpoint held (zero voltages or torques).

Actions are made before the timed region; only ``step()`` is timed, the episode infos and
autoresets included. The regimes alternate, ``--rounds`` times, each round stepping for about
``--seconds``, so that the machine's drift hits all alike; each figure is the median over the
rounds, with the share of envs whose episode ended per step. Every SIMD level the CPU has
(``--simd all``: scalar, sse2, avx, avx512; or a comma list) runs in its own process with
``WHEELGYM_SIMD`` set, since the level is detected once per process. Prints the CPU model with
each level's table and the ratio ``random / baseline`` of time per env-step, and writes
``bench_regimes.json`` and ``bench_regimes.png`` (env-steps/s against N at the widest level).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_peers import cpu_model  # noqa: E402

REGIMES = ("baseline", "random", "random_pre", "constant")
LEVELS = ("scalar", "sse2", "avx", "avx512")


class Run:
    """One regime's batch and its action maker."""

    def __init__(self, env_id: str, n: int, threads: int, regime: str, seed: int) -> None:
        import wheelgym

        self.venv = wheelgym.make_vec(env_id, n, seed=seed, num_threads=threads)
        self.venv.reset(seed=seed)
        self.regime = regime
        self.n = n
        self.rng = np.random.default_rng(seed)
        space = self.venv.single_action_space
        self.discrete = not hasattr(space, "low")
        if self.discrete:
            self.k = int(space.n)
            self.constant = np.zeros(n, dtype=np.int64)
        else:
            self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)
            self.constant = np.tile(((self.low + self.high) / 2).astype(np.float32), (n, 1))
        self.steps = 0
        self.ended = 0
        self.steps_taken = 0
        self.pool = [self.draw() for _ in range(64)] if regime == "random_pre" else []

    def draw(self) -> np.ndarray:
        if self.discrete:
            return self.rng.integers(0, self.k, size=self.n)
        return self.rng.uniform(self.low, self.high, size=(self.n, len(self.low))).astype(np.float32)

    def action(self) -> np.ndarray:
        if self.regime == "baseline":
            return self.venv.baseline_actions()
        if self.regime == "constant":
            return self.constant
        if self.regime == "random_pre":
            return self.pool[self.steps_taken % len(self.pool)]
        return self.draw()

    def time(self, seconds: float, min_steps: int = 20) -> float:
        """Env-steps/s of ``step()`` over about ``seconds``."""
        spent, steps = 0.0, 0
        while spent < seconds or steps < min_steps:
            a = self.action()
            self.steps_taken += 1
            t = time.perf_counter()
            _, _, term, trunc, _ = self.venv.step(a)
            spent += time.perf_counter() - t
            steps += 1
            self.ended += int(np.count_nonzero(term | trunc))
        self.steps += steps
        return steps * self.n / spent

    def close(self) -> None:
        self.venv.close()


def measure_level(envs: list[str], sizes: list[int], threads: list[int], rounds: int, seconds: float) -> dict:
    """Every (env, N, threads) at this process's SIMD level."""
    import wheelgym

    rows = []
    for env_id in envs:
        for n in sizes:
            for t in threads:
                runs = {r: Run(env_id, n, t, r, seed=0) for r in REGIMES}
                for run in runs.values():  # warm-up
                    run.time(0.02, min_steps=3)
                    run.steps = run.ended = 0
                rates: dict[str, list[float]] = {r: [] for r in REGIMES}
                for _ in range(rounds):
                    for r, run in runs.items():
                        rates[r].append(run.time(seconds))
                row = {"env": env_id, "n": n, "threads": t}
                for r, run in runs.items():
                    row[r] = statistics.median(rates[r])
                    row[f"{r}_rounds"] = rates[r]
                    row[f"{r}_ended_per_step"] = run.ended / max(1, run.steps * n)
                    run.close()
                row["random_over_baseline"] = row["baseline"] / row["random"]
                row["random_pre_over_baseline"] = row["baseline"] / row["random_pre"]
                rows.append(row)
                print(
                    f"  {env_id:14} N={n:5} T={t}: "
                    + "  ".join(f"{r} {row[r] / 1e6:7.3f} M/s" for r in REGIMES)
                    + f"  random/baseline {row['random_over_baseline']:.2f}x ({row['random_pre_over_baseline']:.2f}x drawn before)",
                    file=sys.stderr,
                    flush=True,
                )
    return {"simd": wheelgym.simd_level(), "rows": rows}


def table(level: dict) -> str:
    lines = [
        "| env | N | threads | baseline (M/s) | random (M/s) | random, drawn before (M/s) | constant (M/s) "
        "| random / baseline | drawn before / baseline | ended per step (random) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in level["rows"]:
        lines.append(
            f"| {r['env']} | {r['n']} | {r['threads']} | {r['baseline'] / 1e6:.3f} | {r['random'] / 1e6:.3f} "
            f"| {r['random_pre'] / 1e6:.3f} | {r['constant'] / 1e6:.3f} | {r['random_over_baseline']:.2f}× "
            f"| {r['random_pre_over_baseline']:.2f}× | {100 * r['random_ended_per_step']:.2f} % |"
        )
    return "\n".join(lines)


def supported_levels() -> list[str]:
    """The levels this CPU runs, narrowest first (wheelgym caps at the widest it has)."""
    import wheelgym

    best = wheelgym.simd_level()
    return list(LEVELS[: LEVELS.index(best) + 1])


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    level = result["levels"][-1]
    envs = sorted({r["env"] for r in level["rows"]}, key=[r["env"] for r in level["rows"]].index)
    t = max(r["threads"] for r in level["rows"])
    fig, axes = plt.subplots(1, len(envs), figsize=(4.2 * len(envs), 3.6), squeeze=False)
    for ax, env_id in zip(axes[0], envs):
        rows = [r for r in level["rows"] if r["env"] == env_id and r["threads"] == t]
        ns = [r["n"] for r in rows]
        for regime, style in zip(REGIMES, ("o-", "s--", "d-.", "^:")):
            ax.plot(ns, [r[regime] for r in rows], style, label=regime)
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("N (envs)")
        ax.set_title(env_id)
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("env-steps/s")
    axes[0][0].legend()
    fig.suptitle(f"{result['cpu']}, SIMD {level['simd']}, {t} threads", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> dict | None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", nargs="+", default=["LineFollow-v0", "Snake-v0", "Gyrowheel-v0"])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 256, 4096])
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--simd", default="all", help="'all' the CPU has, or a comma list of scalar,sse2,avx,avx512")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=0.25, help="stepping time per regime and round")
    ap.add_argument("--out", type=Path, default=Path("out/bench_regimes"))
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.seconds <= 0 or min(args.sizes) < 1 or min(args.threads) < 1:
        ap.error("--rounds, --sizes and --threads must be >= 1 and --seconds > 0")
    if args.worker:
        print(json.dumps(measure_level(args.envs, args.sizes, args.threads, args.rounds, args.seconds)))
        return None
    have = supported_levels()
    levels = have if args.simd == "all" else args.simd.split(",")
    for lv in levels:
        if lv not in LEVELS:
            ap.error(f"--simd: {lv!r} is not one of {', '.join(LEVELS)}")
        if lv not in have:
            ap.error(f"--simd: this CPU has no {lv} (its widest level is {have[-1]})")
    result = {"cpu": cpu_model(), "cores": os.cpu_count(), "levels": []}
    print(f"CPU: {result['cpu']} ({result['cores']} logical cores); SIMD levels: {', '.join(levels)}")
    for lv in levels:
        print(f"\n## SIMD level {lv}", flush=True)
        cmd = [sys.executable, __file__, "--worker", "--rounds", str(args.rounds), "--seconds", str(args.seconds)]
        cmd += ["--envs", *args.envs, "--sizes", *map(str, args.sizes), "--threads", *map(str, args.threads)]
        out = subprocess.run(cmd, env={**os.environ, "WHEELGYM_SIMD": lv}, check=True, stdout=subprocess.PIPE, text=True)
        level = json.loads(out.stdout)
        assert level["simd"] == lv, (level["simd"], lv)
        result["levels"].append(level)
        print(table(level), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_regimes.json").write_text(json.dumps(result, indent=1))
    if not args.no_plot:
        plot(result, args.out / "bench_regimes.png")
    print(f"\nwrote {args.out}/bench_regimes.json" + ("" if args.no_plot else " and bench_regimes.png"))
    return result


if __name__ == "__main__":
    main()
