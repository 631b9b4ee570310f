#!/usr/bin/env bash
# A small, reproducible cpu-preset comparison on LiftBarrier: CLS-DP vs w/o CLS vs DP.
# Demo seeds 0.. (the first 40 successes), evaluation seeds 1000000..1000019, held-out
# instructions, DDIM-10. About an hour on a 2-core CPU. Writes docs/results/liftbarrier_cpu/
# (results files) and docs/results/liftbarrier_cpu_report.{md,json,png}.
set -euo pipefail
cd "$(dirname "$0")/.."
CLSDP=.venv/bin/clsdp
OUT=outputs/liftbarrier_cpu
RESULTS=docs/results/liftbarrier_cpu
CAM=(--camera-height 128 --camera-width 128)
EVAL=(--task LiftBarrier --episodes 20 --workers 2 --sampler ddim --num-inference-steps 10 "${CAM[@]}")

$CLSDP demos --task LiftBarrier --num 40 --workers 2 --out "$OUT/demos" "${CAM[@]}"
$CLSDP data build --demos "$OUT/demos/LiftBarrier" --out "$OUT/LiftBarrier.zarr" --image-size 64 --overwrite
$CLSDP train contextualizer --dataset "$OUT/LiftBarrier.zarr" --out "$OUT/clsdp" --steps 800 --seed 0
$CLSDP train action-expert --dataset "$OUT/LiftBarrier.zarr" --out "$OUT/clsdp" --steps 1500 --seed 0
$CLSDP train action-expert --method wo_cls --dataset "$OUT/LiftBarrier.zarr" --out "$OUT/wo_cls" --steps 1500 --seed 0
$CLSDP train action-expert --method dp --dataset "$OUT/LiftBarrier.zarr" --out "$OUT/dp" --steps 1500 --seed 0
for method in clsdp wo_cls dp; do
  $CLSDP eval "${EVAL[@]}" --method "$method" --checkpoint "$OUT/$method" --out "$RESULTS/LiftBarrier_$method.json"
done
$CLSDP report --results "$RESULTS" --out docs/results/liftbarrier_cpu_report
