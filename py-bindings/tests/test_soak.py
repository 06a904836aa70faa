"""The soak (``soak.py``, issue 16 item 2) in its CI size: one minute of three client processes
against one env server, one killed and restarted every 5 s, every result bit-identical to its
in-process twin, no error, the server's memory flat and no shared memory left behind."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def test_a_minute_of_clients_killed_and_restarted_loses_nothing(tmp_path, capsys):
    path = Path(__file__).with_name("soak.py")
    spec = importlib.util.spec_from_file_location("soak", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["soak"] = mod
    spec.loader.exec_module(mod)
    code = mod.main(["--seconds", "60", "--clients", "3", "--kill-every", "5", "--out", str(tmp_path), "--no-plot"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert " 0 mismatches, 0 errors" in out and "server alive True" in out, out
