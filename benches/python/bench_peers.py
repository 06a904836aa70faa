"""CartPole-v1 env-steps/s through each engine's Python API, side by side.

    bash benches/python/setup_peers.sh            # .venv-peers: the peers and wheelgym
    .venv-peers/bin/python benches/python/bench_peers.py [--sizes 1,16,256,4096] [--threads 2]
        [--seconds 1.0] [--rounds 3] [--out out/bench_peers]

Engines, each stepping gymnasium's CartPole-v1 with uniformly random actions (drawn beforehand,
the same arrays for every engine; only ``step`` is timed):

* ``wheelgym``: ``wheelgym.make_vec("CartPole-v1", N)`` in-process, on ``--threads`` threads;
* ``wheelgym-server``: the same batch on a private env server over shared memory;
* ``gymnasium-vector``: gymnasium's ``CartPoleVectorEnv`` (numpy arrays, one process);
* ``gymnasium-sync``: gymnasium's ``SyncVectorEnv`` over N ``CartPoleEnv``;
* ``envpool``: EnvPool's ``CartPole-v1``, synchronous (``batch_size = N``), ``--threads`` threads;
* ``rlox``: rlox's native vectorized CartPole (``rlox.VecEnv``, stepped in Rust);
* PufferLib's native CartPole is not measured: its 3.0.0 is a source distribution whose build
  downloads from the network and fails without it, and 2.0.2 (the newest with a CPython 3.11
  wheel) ships no CartPole among its native ``ocean`` envs.

A peer whose package is missing is skipped with a note (the peers come from
``benches/python/requirements-peers.txt``, not from the test setup). Rounds alternate engine by
engine, so that the machine's drift hits every engine alike; each figure is the best of
``--rounds``. Prints the CPU model and wheelgym's SIMD level with the table, and writes
``bench_peers.json`` and ``bench_peers.png`` (env-steps/s against N, log-log).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Callable

import numpy as np

#: An engine: make(n, threads) -> (step(actions), close(), prepare(actions)): `prepare` turns
#: an int64 action array into what `step` takes (done before timing); None if missing.
Factory = Callable[[int, int], tuple[Callable[[np.ndarray], object], Callable[[], None], Callable[[np.ndarray], np.ndarray]]]


def _same(a: np.ndarray) -> np.ndarray:
    return a


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def _wheelgym(backend: str) -> Factory | None:
    try:
        import wheelgym
    except ImportError:
        return None

    def make(n: int, threads: int):
        kw = {"num_threads": threads} if backend == "inprocess" else {}
        if backend == "server":
            from wheelgym.server import LocalServer

            server = LocalServer(threads=threads)
            kw = {"backend": "server", "server": server.name}
        venv = wheelgym.make_vec("CartPole-v1", n, seed=0, **kw)
        venv.reset(seed=0)

        def close():
            venv.close()
            if backend == "server":
                server.stop()

        return venv.step, close, _same

    return make


def _gymnasium(mode: str) -> Factory | None:
    try:
        import gymnasium as gym
    except ImportError:
        return None

    def make(n: int, threads: int):
        venv = gym.make_vec("CartPole-v1", num_envs=n, vectorization_mode=mode)
        venv.reset(seed=0)
        return venv.step, venv.close, _same

    return make


def _envpool() -> Factory | None:
    try:
        import envpool
    except ImportError:
        return None

    def make(n: int, threads: int):
        env = envpool.make_gymnasium("CartPole-v1", num_envs=n, batch_size=n, num_threads=threads, seed=0)
        env.reset()
        return env.step, env.close, lambda a: a.astype(np.int32)

    return make


def _rlox() -> Factory | None:
    try:
        import rlox
    except ImportError:
        return None
    vec = getattr(rlox, "VecEnv", None)
    if vec is None:
        return None

    def make(n: int, threads: int):
        # rlox's native CartPole, stepped in Rust (its own thread count: not settable here).
        env = vec(n, seed=0, env_id="CartPole-v1")
        env.reset_all()
        return env.step_all, lambda: None, lambda a: a.astype(np.uint32)

    return make


def engines() -> dict[str, Factory | None]:
    return {
        "wheelgym": _wheelgym("inprocess"),
        "wheelgym-server": _wheelgym("server"),
        "gymnasium-vector": _gymnasium("vector_entry_point"),
        "gymnasium-sync": _gymnasium("sync"),
        "envpool": _envpool(),
        "rlox": _rlox(),
    }


def measure(factory: Factory, n: int, threads: int, seconds: float, actions: list[np.ndarray]) -> float:
    """Env-steps/s of ``step`` alone over about ``seconds`` (after a short warm-up)."""
    step, close, prepare = factory(n, threads)
    actions = [prepare(a) for a in actions]
    try:
        for a in actions[:8]:
            step(a)
        steps, elapsed, k = 0, 0.0, 0
        while elapsed < seconds:
            a = actions[k % len(actions)]
            t0 = time.perf_counter()
            step(a)
            elapsed += time.perf_counter() - t0
            steps += 1
            k += 1
        return steps * n / elapsed
    finally:
        close()


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1,16,256,4096", help="comma-separated N (default 1,16,256,4096)")
    ap.add_argument("--threads", type=int, default=2, help="threads for the engines that take them (default 2)")
    ap.add_argument("--seconds", type=float, default=1.0, help="timed stepping per measurement (default 1 s)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds; the best is kept (default 3)")
    ap.add_argument("--engines", default=None, help="comma-separated subset of the engines (default: all present)")
    ap.add_argument("--out", type=Path, default=Path("out/bench_peers"), help="directory for the JSON and the plot")
    ap.add_argument("--no-plot", action="store_true", help="skip the plot")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    present = engines()
    wanted = list(present) if args.engines is None else args.engines.split(",")
    missing = [e for e in wanted if present.get(e) is None]
    run = [e for e in wanted if present.get(e) is not None]
    rng = np.random.default_rng(0)
    actions = {n: [rng.integers(0, 2, n).astype(np.int64) for _ in range(64)] for n in sizes}
    try:
        import wheelgym

        simd = wheelgym.simd_level()
    except ImportError:
        simd = "n/a"
    header = f"CPU: {cpu_model()}, wheelgym SIMD level: {simd}, {args.threads} threads, random actions"
    print(header)
    if missing:
        print(f"skipped (not installed): {', '.join(missing)}")
    best: dict[str, dict[int, float]] = {e: {} for e in run}
    for _ in range(args.rounds):
        for n in sizes:
            for e in run:
                r = measure(present[e], n, args.threads, args.seconds, actions[n])
                best[e][n] = max(best[e].get(n, 0.0), r)
    print(f"{'engine':<18}" + "".join(f"{'N=' + str(n):>14}" for n in sizes) + "   (env-steps/s)")
    for e in run:
        print(f"{e:<18}" + "".join(f"{best[e][n]:>14,.0f}" for n in sizes))
    peers = [e for e in run if not e.startswith("wheelgym")]
    if "wheelgym" in run and peers:
        ratios = [best["wheelgym"][n] / max(best[p][n] for p in peers) for n in sizes]
        print(f"{'wheelgym / best peer':<18}" + "".join(f"{r:>13.1f}x" for r in ratios))
    result = {"header": header, "sizes": sizes, "threads": args.threads, "best": best, "skipped": missing,
              "versions": versions(run)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_peers.json").write_text(json.dumps(result, indent=1))
    if not args.no_plot:
        plot(result, args.out / "bench_peers.png")
    return result


def versions(run: list[str]) -> dict[str, str]:
    import importlib.metadata as md

    out = {}
    for pkg in ("wheelgym", "gymnasium", "numpy", "envpool", "rlox"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            pass
    return out


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    for e, rates in result["best"].items():
        ns = sorted(int(n) for n in rates)
        ax.loglog(ns, [rates[n] for n in ns], "o-", label=e)
    ax.set_xlabel("N (envs)")
    ax.set_ylabel("env-steps/s")
    ax.set_title("CartPole-v1, random actions")
    ax.text(0.01, 0.01, result["header"], transform=ax.transAxes, fontsize=6)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    main()
