#!/usr/bin/env bash
# A virtualenv for benches/python/bench_peers.py and bench_mujoco.py: the peer engines of requirements-peers.txt
# and a release build of wheelgym from this checkout (needs .venv from .ci/setup for maturin).
#   bash benches/python/setup_peers.sh && .venv-peers/bin/python benches/python/bench_peers.py
set -euo pipefail
cd "$(dirname "$0")/../.."
export CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-2}"
[ -x .venv/bin/maturin ] || bash .ci/setup
[ -x .venv-peers/bin/python ] || python3 -m venv .venv-peers
.venv-peers/bin/python -m pip install --quiet --upgrade pip
.venv-peers/bin/python -m pip install --quiet -r benches/python/requirements-peers.txt
rm -rf target/wheels-peers
.venv/bin/maturin build --release --quiet -m py-bindings/Cargo.toml -i .venv-peers/bin/python -o target/wheels-peers
.venv-peers/bin/python -m pip install --quiet --force-reinstall --no-deps target/wheels-peers/wheelgym-*.whl
.venv-peers/bin/python -c "import wheelgym, envpool, rlox, mujoco; print('peers ready: wheelgym', wheelgym.__version__, 'envpool', envpool.__version__, 'mujoco', mujoco.__version__)"
