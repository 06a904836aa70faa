#!/usr/bin/env bash
# Every benchmark of the README's "Benchmarks" section, in one run, into out/benchmarks/:
# the criterion benches (the full steps beside the bare integrations, the closed loop), the
# Python suites (beside numpy and pure Python, through the env server, the action regimes at
# every SIMD level the CPU has) and, when .venv-peers exists (bash benches/python/setup_peers.sh),
# the engines side by side on CartPole-v1 and the Gyrowheel against MuJoCo. Each writes its table and plot; machine.txt records
# the CPU, its SIMD levels and the versions, since a figure means something only with them.
#
#   bash benches/run_all.sh            # about 25 minutes on the 2-core development VM
#   QUICK=1 bash benches/run_all.sh    # short rounds, to check that everything runs (~5 min)
#
# Nothing else should run on the machine meanwhile: the figures are wall-clock rates.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"
OUT=out/benchmarks
mkdir -p "$OUT"
[ -x .venv/bin/python ] || bash .ci/setup
PY=.venv/bin/python

{
  echo "date: $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //')"
  echo "logical cores: $(nproc)"
  echo "cpu flags: $(grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -E '^(sse2|avx|avx2|fma|avx512f)$' | sort -u | tr '\n' ' ')"
  echo "wheelgym simd level: $($PY -c 'import wheelgym; print(wheelgym.simd_level())')"
  echo "rustc: $(rustc --version)"
  echo "python: $($PY --version 2>&1)"
  $PY -c 'import numpy, gymnasium; print("numpy", numpy.__version__, "gymnasium", gymnasium.__version__)'
  echo "commit: $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
} > "$OUT/machine.txt"
cat "$OUT/machine.txt"

if [ -n "${QUICK:-}" ]; then
  CRIT=(-- --warm-up-time 0.1 --measurement-time 0.2 --sample-size 10)
  SECONDS_PY=0.1; ROUNDS=1
else
  CRIT=()
  SECONDS_PY=1.0; ROUNDS=3
fi

echo "== criterion: line_follow, snake, gyrowheel, closed_loop"
for b in line_follow snake gyrowheel closed_loop; do
  cargo bench -q -p wheelgym-benches --bench "$b" "${CRIT[@]}" 2>&1 | tee "$OUT/criterion_$b.txt" | grep -E "time:|thrpt:|^[a-z_]+/" || true
done

echo "== Python: wheelgym beside numpy and pure Python (LineFollow)"
$PY benches/python/bench_throughput.py --seconds "$SECONDS_PY" --out "$OUT/bench_throughput.png" \
  --json "$OUT/bench_throughput.json" | tee "$OUT/bench_throughput.txt"

echo "== Python: through the env server"
$PY benches/python/bench_server.py --seconds "$SECONDS_PY" | tee "$OUT/bench_server.txt"

echo "== Python: the action regimes at every SIMD level"
if [ -n "${QUICK:-}" ]; then REG=(--rounds 1 --seconds 0.05); else REG=(); fi
$PY benches/python/bench_regimes.py "${REG[@]}" --out "$OUT/bench_regimes" | tee "$OUT/bench_regimes.txt"

if [ -x .venv-peers/bin/python ]; then
  echo "== the engines side by side (CartPole-v1)"
  bash benches/python/setup_peers.sh   # this checkout's wheelgym into .venv-peers
  .venv-peers/bin/python benches/python/bench_peers.py --seconds "$SECONDS_PY" --rounds "$ROUNDS" \
    --out "$OUT/bench_peers" | tee "$OUT/bench_peers.txt"
  echo "== Gyrowheel against MuJoCo"
  if [ -n "${QUICK:-}" ]; then MJ=(--rounds 1 --seconds 0.1 --timesteps 0.002,0.001); else MJ=(); fi
  .venv-peers/bin/python benches/python/bench_mujoco.py "${MJ[@]}" --out "$OUT/mujoco" | tee "$OUT/bench_mujoco.txt"
else
  echo "== the engines side by side and MuJoCo: skipped (run bash benches/python/setup_peers.sh first)"
fi
echo "wrote $OUT"
