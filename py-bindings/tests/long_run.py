"""Long runs: every environment under uniformly random actions on its randomized scenario, with
every output checked for NaN and infinity and the process's memory watched.

    .venv/bin/python py-bindings/tests/long_run.py [--steps 1e8] [--envs 4096] [--threads 2]
        [--only LineFollow-v0,...] [--json out/long_run.json]

For each environment (its shipped ``*_randomized.toml`` scenario where it has one, else its
default), a batch of ``--envs`` envs steps until ``--steps`` env-steps, with actions drawn
uniformly from the action space (integers for a discrete task) every step, so that episodes
end by every termination and autoresets redraw the randomized parameters all the time. After
every step the observations, rewards and, where episodes ended, the final observations and
metrics must be finite where the spaces are bounded (observations inside their declared bounds)
and never NaN; every 1/20 of the run the physical state and parameters are read out and checked
too. The resident memory (RSS, from /proc/self/status) is sampled after a warm-up of 5 % and at
the end: "flat" means it grew by less than ``--rss-slack`` MB. Prints a line per environment and
exits non-zero on any finding. CI runs 10^6 env-steps per environment
(``test_long_run.py``); 10^8 is the documented run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import wheelgym

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def scenario(env_id: str) -> str | None:
    """The env's randomized scenario file, if it ships one."""
    stem = {"LineFollow-v0": "line_follow", "Snake-v0": "snake", "Gyrowheel-v0": "gyrowheel"}.get(env_id)
    if stem is None:
        return None
    path = CONFIGS / f"{stem}_randomized.toml"
    return str(path) if path.exists() else None


def run(env_id: str, steps: int, n: int, threads: int, seed: int = 0) -> dict:
    config = scenario(env_id)
    venv = wheelgym.make_vec(env_id, n, config=config, seed=seed, num_threads=threads, autoreset_mode="same_step")
    rng = np.random.default_rng(seed)
    space = venv.single_observation_space
    lo, hi = space.low, space.high
    act = venv.single_action_space
    discrete = hasattr(act, "n")
    iters = max(1, -(-steps // n))
    findings: list[str] = []
    ends = 0
    venv.reset(seed=seed)
    t0 = time.perf_counter()
    warm = max(1, iters // 20)
    rss_start = rss_end = float("nan")
    for k in range(iters):
        if discrete:
            a = rng.integers(0, act.n, n)
        else:
            a = rng.uniform(act.low, act.high, (n, act.shape[0])).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        bad_obs = ~((obs >= lo) & (obs <= hi))
        if bad_obs.any() or not np.isfinite(rew).all():
            i, j = np.argwhere(bad_obs)[0] if bad_obs.any() else (int(np.flatnonzero(~np.isfinite(rew))[0]), -1)
            findings.append(f"step {k}: env {i}: observation {j} = {obs[i, j] if j >= 0 else rew[i]}")
            break
        ended = term | trunc
        if ended.any():
            ends += int(ended.sum())
            fin = info["final_info"]["episode"]
            for name, v in fin.items():
                if name == "end_reason":
                    continue
                vals = np.asarray(v, dtype=float)[ended]
                if np.isnan(vals).any():
                    findings.append(f"step {k}: episode info {name!r} is NaN")
            fo = np.stack([info["final_obs"][i] for i in np.flatnonzero(ended)])
            if not ((fo >= lo) & (fo <= hi)).all():
                findings.append(f"step {k}: a final observation outside its bounds")
        if k % max(1, iters // 20) == 0:
            for what, d in (("state", venv.state()), ("params", venv.params())):
                for name, v in d.items():
                    if np.isnan(v).any():
                        findings.append(f"step {k}: {what} {name!r} is NaN")
        if k == warm:
            rss_start = rss_mb()
        if findings:
            break
    wall = time.perf_counter() - t0
    rss_end = rss_mb()
    venv.close()
    return {
        "env": env_id,
        "config": Path(config).name if config else "defaults",
        "env_steps": (k + 1) * n,
        "episodes_ended": ends,
        "seconds": wall,
        "env_steps_per_s": (k + 1) * n / wall,
        "rss_mb_after_warmup": rss_start,
        "rss_mb_end": rss_end,
        "findings": findings,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=float, default=1e8, help="env-steps per environment (default 1e8)")
    ap.add_argument("--envs", type=int, default=4096, help="envs per batch (default 4096)")
    ap.add_argument("--threads", type=int, default=2, help="stepping threads (default 2)")
    ap.add_argument("--only", default=None, help="comma-separated environment ids (default: every one)")
    ap.add_argument("--rss-slack", type=float, default=32.0, help="MB of RSS growth still called flat (default 32)")
    ap.add_argument("--json", type=Path, default=None, help="write the results there")
    args = ap.parse_args(argv)
    ids = wheelgym.env_ids() if args.only is None else args.only.split(",")
    results, failed = [], False
    for env_id in ids:
        r = run(env_id, int(args.steps), args.envs, args.threads)
        growth = r["rss_mb_end"] - r["rss_mb_after_warmup"]
        flat = not (growth > args.rss_slack)
        r["rss_flat"] = flat
        ok = not r["findings"] and flat
        failed |= not ok
        results.append(r)
        print(f"{env_id:<14} {r['config']:<28} {r['env_steps']:>13,} env-steps {r['episodes_ended']:>11,} episodes "
              f"{r['seconds']:>8.1f} s ({r['env_steps_per_s'] / 1e6:.2f} M/s)  RSS {r['rss_mb_after_warmup']:.0f} -> "
              f"{r['rss_mb_end']:.0f} MB  {'ok' if ok else 'FAILED: ' + '; '.join(r['findings'][:3] or ['RSS grew'])}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
