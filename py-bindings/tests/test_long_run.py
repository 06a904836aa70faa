"""The long run (``long_run.py``, issue 16 item 4) in its CI size: 10^6 env-steps per
environment under random actions on the randomized scenarios, no NaN or infinity in any
output, memory flat."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def test_a_million_random_env_steps_per_environment_stay_finite_and_flat(capsys):
    path = Path(__file__).with_name("long_run.py")
    spec = importlib.util.spec_from_file_location("long_run", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["long_run"] = mod
    spec.loader.exec_module(mod)
    assert mod.main(["--steps", "1e6", "--envs", "1024"]) == 0, capsys.readouterr().out
    out = capsys.readouterr().out
    assert out.count(" ok") >= 4, out
