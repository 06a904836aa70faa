"""A short smoke run of bench_regimes.py: every regime at two SIMD levels, in worker processes."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent


def load():
    sys.path.insert(0, str(HERE))
    spec = importlib.util.spec_from_file_location("bench_regimes", HERE / "bench_regimes.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_regimes_runs_every_regime_per_level(tmp_path, capsys):
    bench = load()
    result = bench.main(["--envs", "LineFollow-v0", "CartPole-v1", "--sizes", "1", "8", "--threads", "1",
                         "--simd", "scalar,sse2", "--rounds", "2", "--seconds", "0.01", "--out", str(tmp_path),
                         "--no-plot"])
    out = capsys.readouterr().out
    assert "CPU:" in out and "## SIMD level scalar" in out and "## SIMD level sse2" in out
    assert [lv["simd"] for lv in result["levels"]] == ["scalar", "sse2"]
    for level in result["levels"]:
        assert {(r["env"], r["n"]) for r in level["rows"]} == {(e, n) for e in ("LineFollow-v0", "CartPole-v1") for n in (1, 8)}
        for row in level["rows"]:
            for regime in bench.REGIMES:
                assert row[regime] > 0 and len(row[f"{regime}_rounds"]) == 2
    saved = json.loads((tmp_path / "bench_regimes.json").read_text())
    assert saved["cpu"] == result["cpu"]


def test_bench_regimes_refuses_a_level_the_cpu_lacks(tmp_path):
    bench = load()
    with pytest.raises(SystemExit):
        bench.main(["--simd", "avx1024", "--out", str(tmp_path)])
