#!/usr/bin/env bash
# Ablation behind the cpu recipe's diffusion settings (docs/learning.md): the same "w/o CLS" policy
# of agent 0 on the same 100 LiftBarrier demos, trained with epsilon or x0 ("sample") prediction,
# everything else the cpu preset; open-loop error logged every 1000 steps with the deployment
# sampler (DDIM-10), then both samplers compared on the final checkpoints. ~45 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=.venv/bin/clsdp
OUT=${OUT:-outputs/experiments/prediction_type}
export OMP_NUM_THREADS=1
mkdir -p "$OUT"
$CLSDP demos --task LiftBarrier --num 100 --workers 2 --out "$OUT/demos" --camera-height 128 --camera-width 128 > "$OUT/demos.log" 2>&1
[ -d "$OUT/LiftBarrier.zarr" ] || $CLSDP data build --demos "$OUT/demos/LiftBarrier" --out "$OUT/LiftBarrier.zarr" --image-size 64 --val-ratio 0.1
for prediction in epsilon sample; do
  $CLSDP train action-expert --method wo_cls --dataset "$OUT/LiftBarrier.zarr" --out "$OUT/$prediction" --agent 0 \
    --seed 0 --resume --override action_expert.diffusion.prediction_type=$prediction > "$OUT/$prediction.log" 2>&1 &
done
wait
for prediction in epsilon sample; do
  $CLSDP diagnose open-loop --checkpoint "$OUT/$prediction" --dataset "$OUT/LiftBarrier.zarr" \
    --samplers ddim:10 ddpm ddim:5 --episodes 4 --out "$OUT/$prediction/diagnose"
done
$CLSDP diagnose curves --runs "$OUT/epsilon" "$OUT/sample" --out "$OUT/curves"
