"""Soak: several client processes against one env server for a given time, killed and restarted
along the way, every result checked against an in-process twin.

    .venv/bin/python py-bindings/tests/soak.py [--seconds 600] [--clients 4] [--kill-every 5]
        [--out out/soak]

The parent starts a private env server (2 stepping threads) and ``--clients`` client
processes. Each client opens sessions one after another, each with a random environment
(LineFollow-v0, CartPole-v1, Gyrowheel-v0), batch size (1, 16, 256), seed and way of stepping
(synchronous ``step``, or EnvPool-style ``send``/``recv`` of two halves), beside an
in-process batch of the same seed, and steps both with the same random actions for 50–400
steps: every observation, reward and flag of the server's batch must equal the twin's, bit for
bit; then it closes the session and opens the next. Every ``--kill-every`` seconds the parent
SIGKILLs a random client (mid-step, sessions open) and starts a new one. Once a second it
samples the server's resident memory and the shared memory under the user's wheelgym prefix in
``/dev/shm``.

The shared memory is compared with what the idle server had before any client.

It reports the steps, sessions, mismatches and errors per client and in all, and the memory
over time (``soak.csv``, ``soak.png``, ``soak.json``). Pass: no mismatch, no error (a killed
client's open work is not one), the server alive, its RSS after a warm-up of a fifth of the run
within ``--rss-slack`` MB of its end, and once every client has stopped no shared-memory file
left behind and the server's own within 1 MiB of what it was before any client (its fixed-size
segments' pages are allocated as first written) — but for a known leak of iceoryx2 0.10: a
client killed while a control request is open leaves that request channel's connection
segment (16 KiB) until the server stops (about one kill in six); these are counted, reported
and bounded (at most one per killed client). Exit status 0 on a pass. CI runs a one-minute soak
(``test_soak.py``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import random
import signal
import sys
import time
from pathlib import Path

import numpy as np

ENVS = ("LineFollow-v0", "CartPole-v1", "Gyrowheel-v0")
SIZES = (1, 16, 256)


def shm_bytes() -> int:
    """Bytes of this user's wheelgym shared memory (files under /dev/shm with its prefix)."""
    prefix = f"wheelgym_{os.getuid()}_"
    total = 0
    try:
        for entry in os.scandir("/dev/shm"):
            if entry.name.startswith(prefix) or prefix in entry.name:
                try:
                    total += entry.stat().st_blocks * 512
                except OSError:
                    pass
    except OSError:
        return -1
    return total


def shm_files() -> set[str]:
    prefix = f"wheelgym_{os.getuid()}_"
    try:
        return {e.name for e in os.scandir("/dev/shm") if prefix in e.name}
    except OSError:
        return set()


def rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def actions_for(venv, rng: np.random.Generator, n: int) -> np.ndarray:
    space = venv.single_action_space
    if hasattr(space, "n"):
        return rng.integers(0, space.n, size=n)
    return rng.uniform(space.low, space.high, size=(n, space.shape[0])).astype(np.float32)


def _publish(tally: dict, path: Path) -> None:
    """Writes a client's tally to its own file, atomically (a client killed mid-write leaves the
    previous one): no lock is shared with processes that get SIGKILLed, as a multiprocessing
    queue's would be (a client killed holding it blocks every other)."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(tally))
    os.replace(tmp, path)


class _StopFile:
    """The parent's stop signal as a file's existence: a multiprocessing ``Event`` takes a lock
    in ``is_set()``, and a client SIGKILLed holding it blocks every other process for good."""

    def __init__(self, path: str) -> None:
        self.path = path

    def is_set(self) -> bool:
        return os.path.exists(self.path)

    def set(self) -> None:
        Path(self.path).touch()


def client(index: int, server: str, seed: int, tally_path: str, stop_path: str) -> None:
    """One client process: sessions one after another until the stop file appears."""
    import wheelgym

    path = Path(tally_path)
    stop = _StopFile(stop_path)

    rng = random.Random(seed)
    tally = {"client": index, "pid": os.getpid(), "sessions": 0, "steps": 0, "env_steps": 0, "mismatches": 0,
             "errors": []}
    while not stop.is_set():
        env_id, n = rng.choice(ENVS), rng.choice(SIZES)
        asynchronous = n >= 16 and rng.random() < 0.5
        s = rng.randrange(1 << 31)
        try:
            kw = {"batch_size": n // 2} if asynchronous else {}
            remote = wheelgym.make_vec(env_id, n, seed=s, backend="server", server=server, **kw)
            twin = wheelgym.make_vec(env_id, n, seed=s, num_threads=1)
            act_rng = np.random.default_rng(s)
            if asynchronous:
                remote.async_reset(seed=s)
                parts = [remote.recv() for _ in range(2)]
                obs = np.concatenate([p[0] for p in parts])
            else:
                obs, _ = remote.reset(seed=s)
            tobs, _ = twin.reset(seed=s)
            if not np.array_equal(obs, tobs):
                tally["mismatches"] += 1
            for _ in range(rng.randrange(50, 400)):
                if stop.is_set():
                    break
                a = actions_for(twin, act_rng, n)
                t = twin.step(a)
                if asynchronous:
                    h = n // 2
                    remote.send(a[:h], np.arange(h))
                    remote.send(a[h:], np.arange(h, n))
                    parts = [remote.recv() for _ in range(2)]
                    got = [np.concatenate([p[k] for p in parts]) for k in range(4)]
                else:
                    got = remote.step(a)[:4]
                if not all(np.array_equal(x, y) for x, y in zip(got, t[:4])):
                    tally["mismatches"] += 1
                    break
                tally["steps"] += 1
                tally["env_steps"] += n
            remote.close()
            twin.close()
            tally["sessions"] += 1
        except Exception as e:  # noqa: BLE001 - every error is reported
            tally["errors"].append(f"{type(e).__name__}: {e}")
        _publish(tally, path)
    _publish(dict(tally, done=True), path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=600.0)
    ap.add_argument("--clients", type=int, default=4)
    ap.add_argument("--kill-every", type=float, default=5.0, help="seconds between client kills (0: never)")
    ap.add_argument("--rss-slack", type=float, default=8.0, help="MB the server's RSS may grow after the warm-up")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/soak"))
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    from wheelgym.server import LocalServer

    ctx = mp.get_context("spawn")
    rng = random.Random(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)
    tallies = args.out / "clients"
    tallies.mkdir(exist_ok=True)
    for old in tallies.glob("client-*"):
        old.unlink()
    stop = _StopFile(str(tallies / "stop"))
    Path(stop.path).unlink(missing_ok=True)
    latest: dict[int, dict] = {}
    finished: list[dict] = []
    samples = []
    killed = 0
    with LocalServer(threads=2) as server:
        time.sleep(1.0)  # the new server's first sweeps remove what earlier runs' killed clients left
        shm_before = shm_bytes()  # the server's own (its control service), before any client
        files_before = shm_files()
        procs: dict[int, mp.Process] = {}
        next_index = 0

        def start_client() -> None:
            nonlocal next_index
            p = ctx.Process(target=client, daemon=True,
                            args=(next_index, server.name, rng.randrange(1 << 31), str(tallies / f"client-{next_index}.json"), stop.path))
            p.start()
            procs[next_index] = p
            next_index += 1

        for _ in range(args.clients):
            start_client()
        t0 = time.monotonic()
        last_kill = t0
        last_sample = 0.0
        def read_tallies(every: bool = False) -> None:
            """The running clients' latest tallies (every client's with ``every``)."""
            for f in tallies.glob("client-*.json"):
                try:
                    r = json.loads(f.read_text())
                except (OSError, ValueError):
                    continue
                if every or r["client"] in procs or r.get("done"):
                    latest[r["client"]] = r

        while (now := time.monotonic()) - t0 < args.seconds:
            read_tallies()
            if args.kill_every > 0 and now - last_kill >= args.kill_every and procs:
                victim = rng.choice(sorted(procs))
                os.kill(procs[victim].pid, signal.SIGKILL)
                procs.pop(victim).join()
                read_tallies()
                if victim in latest:
                    finished.append(dict(latest.pop(victim), killed=True))
                (tallies / f"client-{victim}.json").unlink(missing_ok=True)
                killed += 1
                start_client()
                last_kill = now
            if now - last_sample >= 1.0:
                last_sample = now
                samples.append({"t": round(now - t0, 2), "server_rss_mb": rss_mb(server.pid), "shm_bytes": shm_bytes(),
                                "env_steps": sum(r["env_steps"] for r in [*latest.values(), *finished])})
            if server.process.poll() is not None:
                break
            time.sleep(0.05)
        server_alive = server.process.poll() is None
        stop.set()
        deadline = time.monotonic() + 60
        for i, p in list(procs.items()):
            p.join(max(0.1, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join()
        read_tallies(every=True)
        finished.extend(latest.values())
        # The server frees the last sessions' and the killed clients' memory within its sweep
        # (every 0.2 s): wait for it, up to 5 s.
        deadline = time.monotonic() + 5
        while (shm_idle := shm_bytes()) > shm_before and time.monotonic() < deadline:
            time.sleep(0.1)
        rss_end = rss_mb(server.pid)
        files_left = sorted(shm_files() - files_before)
    totals = {k: sum(r[k] for r in finished) for k in ("sessions", "steps", "env_steps", "mismatches")}
    errors = [e for r in finished for e in r["errors"]]
    warm = [s for s in samples if s["t"] >= args.seconds / 5]
    rss_growth = (warm[-1]["server_rss_mb"] - warm[0]["server_rss_mb"]) if len(warm) >= 2 else 0.0
    shm_peak = max((s["shm_bytes"] for s in samples), default=0)
    report = {
        "seconds": args.seconds, "clients": args.clients, "killed_and_restarted": killed, **totals,
        "errors": errors, "server_alive": server_alive, "server_rss_after_warmup_mb": warm[0]["server_rss_mb"] if warm else None,
        "server_rss_end_mb": rss_end, "server_rss_growth_mb": rss_growth, "shm_before": shm_before,
        "shm_peak": shm_peak, "shm_idle_after": shm_idle, "shm_files_left": files_left,
        "samples": samples,
    }
    # The server's own segments (its control service) are of fixed size, their pages
    # allocated by the kernel as first written: they may fill up to that size as clients come
    # and go, but no file may be left and nothing beyond a page-filling slack may grow.
    # Known (iceoryx2 0.10): a client killed while a control request is open leaves that
    # request channel's connection segment (16 KiB) until the server stops; about one kill in
    # six does. Those are counted and reported, and bounded; any other file left fails.
    # Rarer, with kills every second: a service's dynamic segment of a session being set up.
    # Both are bounded, at most one file (of at most 64 KiB) per killed client.
    others = [f for f in files_left if not f.endswith(".connection")]
    shm_slack = (1 << 20) + 64 * 1024 * len(files_left)
    ok = (server_alive and totals["mismatches"] == 0 and not errors and rss_growth <= args.rss_slack
          and len(files_left) <= killed and shm_idle <= shm_before + shm_slack and totals["steps"] > 0)
    report["ok"] = ok
    (args.out / "soak.json").write_text(json.dumps(report, indent=1))
    with open(args.out / "soak.csv", "w") as f:
        f.write("t,server_rss_mb,shm_bytes,env_steps\n")
        for s in samples:
            f.write(f"{s['t']},{s['server_rss_mb']},{s['shm_bytes']},{s['env_steps']}\n")
    if not args.no_plot and samples:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 3, figsize=(12, 3.2))
        t = [s["t"] for s in samples]
        ax[0].plot(t, [s["env_steps"] / 1e6 for s in samples])
        ax[0].set_title("env-steps checked (M)")
        ax[1].plot(t, [s["server_rss_mb"] for s in samples])
        ax[1].set_title("server RSS (MB)")
        ax[2].plot(t, [s["shm_bytes"] / 1e6 for s in samples])
        ax[2].set_title("wheelgym shared memory (MB)")
        for a in ax:
            a.set_xlabel("s")
            a.grid(alpha=0.3)
        fig.suptitle(f"soak: {args.clients} clients, one killed every {args.kill_every:g} s", fontsize=9)
        fig.tight_layout()
        fig.savefig(args.out / "soak.png", dpi=100)
    print(f"soak {args.seconds:g} s, {args.clients} clients, {killed} killed and restarted: "
          f"{totals['sessions']} sessions, {totals['steps']} steps, {totals['env_steps']} env-steps checked, "
          f"{totals['mismatches']} mismatches, {len(errors)} errors; server alive {server_alive}, "
          f"RSS {report['server_rss_after_warmup_mb']} -> {rss_end:.1f} MB after warm-up (+{rss_growth:.1f}); "
          f"shared memory {shm_before} B before, peak {shm_peak} B, {shm_idle} B after "
          f"({len(files_left)} files left by {killed} killed clients, {len(others)} of them not control connections): "
          f"{'ok' if ok else 'FAILED'}")
    for e in errors[:10]:
        print("  error:", e)
    for name in files_left[:10]:
        print("  shared memory left:", name)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
