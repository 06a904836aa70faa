"""bench_mujoco.py: its theory against the digest's §3.G, and a short smoke run (MuJoCo's parts
run where the ``mujoco`` package is installed, as in .venv-peers; CI has only wheelgym's)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).parent


def load():
    spec = importlib.util.spec_from_file_location("bench_mujoco", HERE / "bench_mujoco.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_mujoco"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_theory_is_the_digests_and_wheelgyms():
    """(5.5) built from the bodies has §3.G's open-loop eigenvalues (printed to 5 decimals) and
    wheelgym's own coefficients; its closed loop under the digest's beta-loop is stable but for
    the first integral's zero root."""
    bench = load()
    p = bench.robot_params()
    A, U = bench.lateral_matrices(p)
    assert np.isclose(p["a11"], A[0, 3] ** -1 * p["H"]) and np.isclose(p["c2"] / p["a22"], A[2, 1])
    ev = bench.lateral_eigenvalues(np.linalg.eigvals(A))
    fall, nut = bench.DIGEST_EIGENVALUES
    assert abs(ev["fall"] - fall) < 5e-6 and abs(ev["rise"] + fall) < 5e-6
    assert abs(ev["nutation"] - 1j * nut) < 5e-6
    closed = A - np.outer(U, [0, 0, 0, bench.K4, bench.K5])
    re = np.sort(np.linalg.eigvals(closed).real)
    assert abs(re[-1]) < 1e-9 and re[-2] < -0.2  # the digest: -0.219 +- 2.617i, -14.34 +- 150.27i, 0


def test_bench_mujoco_smoke(tmp_path):
    bench = load()
    report = bench.main(["--sizes", "1,4", "--rounds", "1", "--seconds", "0.02", "--timesteps", "0.002",
                         "--out", str(tmp_path), "--no-plot"])
    rows = {r["engine"]: r for r in report["responses"]["rows"]}
    # wheelgym's RK4 at 2 ms follows its reference integration closely and (5.5) from a small tilt.
    assert rows["wheelgym"]["vs_reference"] < 1e-4 and rows["wheelgym"]["vs_theory"] < 1e-3
    assert [r["N"] for r in report["throughput"]] == [1, 4] and all(r["wheelgym"] > 0 for r in report["throughput"])
    assert ("MuJoCo" in rows) == (importlib.util.find_spec("mujoco") is not None)
    saved = json.loads((tmp_path / "bench_mujoco.json").read_text())
    assert saved["machine"]["simd"] and (tmp_path / "bench_mujoco.md").exists()


def test_the_mjcf_linearizes_to_the_theory():
    """With the stiff contact and a fine step, MuJoCo's lateral eigenvalues are (5.5)'s within
    the contact's compliance (the static penetration shortens the radius by 0.05 mm)."""
    pytest.importorskip("mujoco")
    bench = load()
    p = bench.robot_params()
    ev = bench.lateral_eigenvalues(bench.Mujoco(p, 1e-5, "implicit", "stiff").eigenvalues())
    fall, nut = bench.DIGEST_EIGENVALUES
    assert abs(ev["fall"] / fall - 1) < 1e-4 and abs(ev["rise"] / -fall - 1) < 1e-4
    assert abs(ev["nutation"].imag / nut - 1) < 1e-5 and abs(ev["nutation"].real) < 0.2
