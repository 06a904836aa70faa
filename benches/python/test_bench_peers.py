"""A short smoke run of bench_peers.py on the engines the test setup has (the peers' own
packages are installed only by setup_peers.sh)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

HERE = Path(__file__).parent


def load():
    spec = importlib.util.spec_from_file_location("bench_peers", HERE / "bench_peers.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_peers"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_bench_peers_runs_and_skips_missing_peers(tmp_path, capsys):
    bench = load()
    engines = "wheelgym,wheelgym-server,gymnasium-vector,gymnasium-sync,envpool,rlox"
    result = bench.main(["--sizes", "1,8", "--seconds", "0.02", "--rounds", "1", "--engines", engines,
                         "--out", str(tmp_path), "--no-plot"])
    out = capsys.readouterr().out
    assert "CPU:" in out and "SIMD level" in out
    for e in ("wheelgym", "wheelgym-server", "gymnasium-vector", "gymnasium-sync"):
        assert set(result["best"][e]) == {1, 8} and all(r > 0 for r in result["best"][e].values())
    for peer in ("envpool", "rlox"):
        assert (peer in result["skipped"]) == (importlib.util.find_spec(peer) is None)
    saved = json.loads((tmp_path / "bench_peers.json").read_text())
    assert saved["sizes"] == [1, 8] and "wheelgym" in saved["versions"]
