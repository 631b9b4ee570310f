#!/usr/bin/env bash
# The state-only diagnostic (docs/learning.md): own qpos + the objects' privileged poses instead of
# the image, on the comparison's dataset (scripts/liftbarrier_cpu.sh), 2000 steps per agent side by
# side, evaluated on the first 20 held-out seeds. Writes docs/learning/state_only/. ~10 min.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=.venv/bin/clsdp
DATA=${DATA:-outputs/liftbarrier_cpu/LiftBarrier.zarr}
RUN=outputs/experiments/state_only
OUT=docs/learning/state_only
export OMP_NUM_THREADS=1
mkdir -p "$RUN" "$OUT"
for agent in 0 1; do
  $CLSDP train action-expert --method state_dp --dataset "$DATA" --out "$RUN" --agent "$agent" --steps 2000 \
    --seed 0 --resume > "$RUN/agent$agent.log" 2>&1 &
done
wait
[ -f "$OUT/LiftBarrier_state_dp.json" ] || $CLSDP eval --task LiftBarrier --method state_dp --checkpoint "$RUN" \
  --episodes 20 --workers 2 --camera-height 128 --camera-width 128 --out "$OUT/LiftBarrier_state_dp.json" 2>&1 | tail -1
$CLSDP diagnose curves --runs "$RUN" --out "$OUT/learning_curves"
