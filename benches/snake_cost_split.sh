#!/usr/bin/env bash
# Snake-v0's step split by part, in instructions per env-step counted by callgrind (exact and
# repeatable, unlike timings on a shared machine; the criterion bench `snake` times the parts
# that run alone). Needs valgrind.
#
#   bash benches/snake_cost_split.sh            # N = 256 envs, 1500 steps (whole episodes)
#   N=4096 K=300 bash benches/snake_cost_split.sh
#
# Parts: the drive's integration (SIMD group step), the locator (Locator::sweep), the on-board
# estimation (OnBoard::update less the virtual ruler: dead reckoning, beacon association and
# mapping, window corrections, replanning), the virtual ruler (OnBoard::read_ruler), the
# observation (write_obs) and the rest of the step (encoders, scoring, reward, bookkeeping,
# autoreset); the baseline's actions, computed between steps, are listed apart.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${N:-256}"
K="${K:-1500}"
mkdir -p out
cargo build --release -q -p wheelgym-benches --example profile_step
PROFILE_ENV=Snake-v0 PROFILE_STEPS="$K" valgrind --tool=callgrind --callgrind-out-file=out/snake.callgrind \
  target/release/examples/profile_step 1 1 "$N" > /dev/null 2>&1
callgrind_annotate --inclusive=yes out/snake.callgrind > out/snake.callgrind.txt
python3 - "$N" "$K" <<'PY'
import re, sys
n, k = int(sys.argv[1]), int(sys.argv[2])
# Each function has several entries (the code of each source file inlined into it); the
# largest, under its definition's own path, is its inclusive total.
inclusive = {}
for line in open("out/snake.callgrind.txt"):
    m = re.match(r"\s*([\d,]+) \([^)]*\)\s+(\S+?):(.+?)( \[.+\])?\s*$", line)
    if m:
        name, v = m.group(3), int(m.group(1).replace(",", ""))
        inclusive[name] = max(inclusive.get(name, 0), v)
def total(pattern):
    return sum(v for name, v in inclusive.items() if re.search(pattern, name))
step = total(r"SnakeTask as env_core::tasks::task::Task>::step_group$")
parts = {
    "integration": total(r"DriveStepper>::step_group_at"),
    "locator": total(r"Locator::sweep"),
    "virtual ruler": total(r"OnBoard::read_ruler$"),
    "observation": total(r"SnakeTask::write_obs$"),
}
parts["estimation"] = total(r"OnBoard::update$") - parts["virtual ruler"]
parts["rest (encoders, scoring, bookkeeping)"] = step - sum(parts.values())
per = n * k
print(f"Snake-v0, N = {n}, {k} steps: {step / per:,.0f} instructions per env-step in the step")
for name, v in parts.items():
    print(f"  {name:<40} {v / per:8,.0f}  ({100 * v / step:4.1f} %)")
print(f"  {'(baseline actions, between steps)':<40} {total(r'DynBatch>::baseline_actions$') / per:8,.0f}")
PY
