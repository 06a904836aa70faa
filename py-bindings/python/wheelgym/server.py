"""The env server from Python: start a private one, list sessions, or run one.

``python -m wheelgym.server serve --name NAME`` runs the same server as the ``env-server``
binary (``cargo build --release -p env-server``) in a process of its own; ``python -m
wheelgym.server list --name NAME`` lists its sessions. :class:`LocalServer` starts one as a
child process, which ``make_vec(..., backend="server", server=None)`` does for a private
server that it stops at ``close()``.
"""

from __future__ import annotations

import argparse
import itertools
import os
import signal
import subprocess
import sys
import time
from typing import Any

from . import _native
from .errors import ServerError

_counter = itertools.count()


def list_sessions(name: str = "default", timeout: float = 5.0) -> list[dict[str, Any]]:
    """The sessions of the running server ``name``; raises :class:`ServerError` if none runs."""
    return list(_native.list_sessions(name, timeout))


def is_running(name: str) -> bool:
    """Whether a server named ``name`` answers."""
    try:
        _native.list_sessions(name, 1.0)
        return True
    except ServerError:
        return False


class LocalServer:
    """A server in a child process (``python -m wheelgym.server serve``), stopped by
    :meth:`stop` (SIGTERM: it closes its sessions and removes its shared memory)."""

    def __init__(self, name: str | None = None, *, threads: int | None = None, max_sessions: int = 16,
                 max_envs: int = 65536, max_sessions_per_client: int = 16, max_memory: int | str | None = None,
                 start_timeout: float = 30.0, log: Any = subprocess.DEVNULL) -> None:
        self.name = name or f"private-{os.getpid()}-{next(_counter)}"
        cmd = [sys.executable, "-m", "wheelgym.server", "serve", "--name", self.name,
               "--max-sessions", str(max_sessions), "--max-envs", str(max_envs),
               "--max-sessions-per-client", str(max_sessions_per_client)]
        if max_memory is not None:
            cmd += ["--max-memory", str(max_memory)]
        if threads is not None:
            cmd += ["--threads", str(int(threads))]
        self.process = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
        deadline = time.monotonic() + start_timeout
        while not is_running(self.name):
            if self.process.poll() is not None:
                raise ServerError(f"the local env server exited at start (status {self.process.returncode})")
            if time.monotonic() > deadline:
                self.stop()
                raise ServerError(f"the local env server did not come up within {start_timeout} s")
            time.sleep(0.02)

    @property
    def pid(self) -> int:
        """The server's process id."""
        return self.process.pid

    def stop(self, timeout: float = 10.0) -> None:
        """Stops the server (idempotent)."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def __enter__(self) -> "LocalServer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def __del__(self) -> None:
        try:
            self.stop()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass


_UNITS = {"": 1, "B": 1, "KiB": 1 << 10, "MiB": 1 << 20, "GiB": 1 << 30, "kB": 10**3, "MB": 10**6, "GB": 10**9}


def parse_size(text: str) -> int:
    """Bytes from ``"8GiB"``, ``"512MiB"``, ``"2GB"`` or a plain number of bytes (the env-server
    binary's ``--max-memory`` syntax)."""
    t = str(text).strip()
    number = t.rstrip("".join(sorted({c for u in _UNITS for c in u})))
    unit = t[len(number):].strip()
    if unit not in _UNITS:
        raise argparse.ArgumentTypeError(f"unknown unit {unit!r} in {text!r} (use B, KiB, MiB, GiB, kB, MB or GB)")
    try:
        value = float(number) * _UNITS[unit]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a size (e.g. 8GiB)") from None
    if not 1 <= value < 1.8e19:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a size of at least one byte")
    return int(value)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m wheelgym.server", description=(
        "Serves wheelgym batches to trainers in other processes over iceoryx2 shared memory "
        "(the same server as the env-server binary). SIGINT/SIGTERM shut it down cleanly."))
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("serve", help="run a server until SIGINT or SIGTERM")
    s.add_argument("--name", default="default", help="the name clients connect with (server=NAME)")
    s.add_argument("--max-sessions", type=int, default=16, help="most sessions open at once")
    s.add_argument("--max-envs", type=int, default=65536, help="most envs in one session")
    s.add_argument("--threads", type=int, default=None, help="threads of the shared stepping pool (default: one per core)")
    s.add_argument("--max-sessions-per-client", type=int, default=16, help="most sessions one client process may have open")
    s.add_argument("--max-memory", type=parse_size, default=None,
                   help="most memory all sessions together may take (their batches and shared memory), "
                        "e.g. 8GiB or 512MiB (default: what the machine has free, checked per session)")
    ls = sub.add_parser("list", help="list the sessions of a running server")
    ls.add_argument("--name", default="default")
    a = p.parse_args(argv)
    if a.command == "serve":
        try:
            _native.serve(a.name, a.max_sessions, a.max_envs, a.threads, a.max_sessions_per_client, a.max_memory)
        except ServerError as e:
            print(f"env-server: {e}", file=sys.stderr)
            return 1
        return 0
    try:
        rows = list_sessions(a.name)
    except ServerError as e:
        print(f"env-server list: {e}", file=sys.stderr)
        return 1
    print(f"{'session':>8} {'env':<16} {'envs':>8} {'client':>10} {'requests':>12} {'env-steps':>14}")
    for r in rows:
        print(f"{r['session']:>8} {r['env_id']:<16} {r['num_envs']:>8} {r['client_pid']:>10} {r['requests']:>12} {r['env_steps']:>14}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
