"""The gyrowheel's Rust equations of motion are what its derivation script generates.

``env-core/derive/gyrowheel.py`` derives the nonlinear model of §5 by Kane's method
(sympy.physics.mechanics) and writes ``env-core/src/models/gyrowheel/generated.rs``; this test
reruns the derivation and fails if the checked-in file differs (edit the script, not the file).
"""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_generated_rust_is_what_the_derivation_gives():
    script = ROOT / "env-core" / "derive" / "gyrowheel.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
