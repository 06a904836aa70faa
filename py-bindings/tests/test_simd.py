"""The SIMD level the batches use never changes a result (see env-core's `simd` module)."""

from __future__ import annotations

import os
import subprocess
import sys

import wheelgym

LEVELS = ["scalar", "sse2", "avx", "avx512"]

ROLLOUT = """
import hashlib, numpy as np, wheelgym
venv = wheelgym.make_vec("LineFollow-v0", 37, overrides={"task.time_limit": 0.5})
obs, _ = venv.reset(seed=7)
h = hashlib.sha256(obs.tobytes())
for t in range(150):
    a = 0.5 + 0.4 * np.sin(0.1 * t + np.arange(37 * 2, dtype=np.float32).reshape(37, 2))
    obs, rew, term, trunc, info = venv.step(a.astype(np.float32))
    for x in (obs, rew, term, trunc):
        h.update(np.ascontiguousarray(x).tobytes())
for name, values in sorted(venv.state().items()):
    h.update(name.encode() + np.ascontiguousarray(values).tobytes())
print(wheelgym.simd_level(), h.hexdigest())
"""


def test_simd_level_is_one_of_the_levels():
    assert wheelgym.simd_level() in LEVELS


def test_results_are_bit_identical_at_every_simd_level():
    best = wheelgym.simd_level()
    runs = {}
    for cap in LEVELS[: LEVELS.index(best) + 1]:
        env = dict(os.environ, WHEELGYM_SIMD=cap)
        out = subprocess.run([sys.executable, "-c", ROLLOUT], env=env, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
        level, digest = out.stdout.split()
        assert level == cap, f"WHEELGYM_SIMD={cap} ran at {level}"
        runs[cap] = digest
    assert len(set(runs.values())) == 1, runs
