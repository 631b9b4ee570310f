#!/usr/bin/env bash
# Fewest DDIM steps at evaluation (issue: half a benchmark cell's wall time): the shipped LiftBarrier
# CLS-DP team (pretrained/LiftBarrier_clsdp, trained with DDIM-10 as its deployment sampler) measured
#  1. open loop: `clsdp diagnose open-loop` with DDIM-10, -5 and -3 on 8 held-out expert demos (demo
#     seeds from 500000 on, which no training run records; 128 px cameras as the team's demos);
#  2. closed loop: `clsdp eval` on the same 50 validation seeds (never the evaluation seeds) with each
#     sampler, then `clsdp report compare` (paired by seed, exact McNemar test).
# Writes docs/learning/eval_sampler/ (~20 min on 2 cores); resumable: finished files are kept.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
TEAM=pretrained/LiftBarrier_clsdp
WORK=${WORK:-outputs/eval_sampler}
OUT=docs/learning/eval_sampler
STEPS=${STEPS:-"10 5 3"}
export OMP_NUM_THREADS=1
mkdir -p "$WORK" "$OUT"
[ -f "$WORK/demos/LiftBarrier/manifest.json" ] || \
  $CLSDP demos --task LiftBarrier --num 8 --seed-start 500000 --workers 2 --camera-height 128 --camera-width 128 \
    --out "$WORK/demos"
[ -d "$WORK/heldout.zarr" ] || $CLSDP data build --demos "$WORK/demos/LiftBarrier" --out "$WORK/heldout.zarr" --image-size 64
samplers=(); for s in $STEPS; do samplers+=("ddim:$s"); done
[ -f "$OUT/open_loop/open_loop.json" ] || \
  $CLSDP diagnose open-loop --checkpoint "$TEAM" --dataset "$WORK/heldout.zarr" --samplers "${samplers[@]}" \
    --episodes 4 --out "$OUT/open_loop"
results=()
for s in $STEPS; do
  [ -f "$OUT/ddim$s.json" ] || $CLSDP eval --task LiftBarrier --method clsdp --checkpoint "$TEAM" --seed-split val \
    --episodes 50 --workers 2 --camera-height 128 --camera-width 128 --sampler ddim --num-inference-steps "$s" \
    --out "$OUT/ddim$s.json" 2>&1 | tail -1
  results+=("$OUT/ddim$s.json")
done
$CLSDP report compare --results "${results[@]}" --out "$OUT/comparison"
