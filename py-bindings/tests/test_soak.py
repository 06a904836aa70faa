"""The soak (``soak.py``, issue 16 item 2) in its CI size: one minute of three client processes
against one env server, one killed and restarted every 5 s, every result bit-identical to its
in-process twin, no error, the server's memory flat and the shared memory killed clients leave
bounded. Run in a child process with a hard time limit, so that a hang fails the test instead of
stalling CI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def test_a_minute_of_clients_killed_and_restarted_loses_nothing(tmp_path):
    soak = Path(__file__).with_name("soak.py")
    cmd = [sys.executable, str(soak), "--seconds", "60", "--clients", "3", "--kill-every", "5", "--out", str(tmp_path),
           "--no-plot"]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert " 0 mismatches, 0 errors" in out.stdout and "server alive True" in out.stdout, out.stdout
