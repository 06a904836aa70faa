#!/usr/bin/env bash
# Regenerates the figures of the controller-tuning docs pages (py-bindings/docs/*.md) from the
# examples, at their default settings; about a minute on the 2-core development VM.
#   bash py-bindings/docs/make_figures.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
py=.venv/bin/python
img=py-bindings/docs/img
out=out/docs
mkdir -p "$img" "$out"
$py examples/tune_ruler_law.py --out "$out/tune_ruler_law" > "$out/tune_ruler_law.txt" 2>/dev/null
$py examples/lqr_vs_ruler_law.py --out "$img/lqr_vs_ruler_law.png" > "$out/lqr_vs_ruler_law.txt"
$py examples/tune_snake_pipeline.py --out "$out/tune_snake" > "$out/tune_snake.txt" 2>/dev/null
$py examples/tune_gyrowheel_beta_loop.py --out "$out/tune_gyrowheel" > "$out/tune_gyrowheel.txt" 2>/dev/null
$py examples/stability_maps.py --out "$out/stability_maps" > "$out/stability_maps.txt"
cp "$out/tune_ruler_law/convergence.png" "$img/tune_ruler_law_convergence.png"
cp "$out/tune_ruler_law/trajectories.png" "$img/tune_ruler_law_trajectories.png"
cp "$out/tune_ruler_law/comparison.png" "$img/tune_ruler_law_comparison.png"
cp "$out/tune_snake/trajectories.png" "$img/tune_snake_trajectories.png"
cp "$out/tune_gyrowheel/search_on_map.png" "$img/tune_gyrowheel_search_on_map.png"
for m in ruler_law_h_x_speed beta_loop_k4_x_k5 beta_loop_k5_x_speed; do
  cp "$out/stability_maps/$m/stability_map.png" "$img/stability_$m.png"
done
# The paper, reproduced: the checks' table and figures (py-bindings/docs/paper-reproduced.md).
$py -m wheelgym repro --out py-bindings/docs --report paper-reproduced.md --figures-dir img > "$out/repro.txt"
echo "figures in $img; the examples' printouts in $out/*.txt"
