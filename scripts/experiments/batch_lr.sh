#!/usr/bin/env bash
# Fewer stage-2 steps to the same open-loop error (issue: half a benchmark cell's wall time): CLS-DP's
# action-expert of agent 0 on the cpu benchmark's 100 LiftBarrier demos (seed 0, 128 px cameras, 64 px
# policy images), one contextualizer per agent trained once, then four stage-2 recipes:
#   ref      batch 32, 8000 steps, lr 3e-4   (the cpu preset)
#   b32_4k   batch 32, 4000 steps, lr 3e-4   (half the steps, half the samples)
#   b64_4k   batch 64, 4000 steps, lr 3e-4   (the same samples in half the steps)
#   b64_4k_lr6  batch 64, 4000 steps, lr 6e-4 (lr scaled with the batch)
# Open loop on the validation episodes every 256,000 samples (eval every 1000 steps at batch 32, 500 at
# 64); two runs side by side, one thread each; the timeline gives each run's wall time (read ratios of
# runs that ran side by side).
# Writes docs/learning/batch_lr/ (curves, each run's metrics.jsonl, the timeline); ~2 h on 2 cores.
# Resumable: finished runs are kept, a stopped one resumes from its last checkpoint. The committed run
# (docs/speed.md) ran the package of one commit while the tree changed: `git worktree add --detach
# outputs/snapshots/REV REV` and CLSDP=".venv/bin/python -m clsdp.cli" PYTHONPATH=$PWD/outputs/snapshots/REV/src.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
WORK=${WORK:-outputs/batch_lr}
OUT=docs/learning/batch_lr
DATA="$WORK/LiftBarrier.zarr"
export OMP_NUM_THREADS=1
mkdir -p "$WORK/logs" "$OUT"
stamp() { echo "$(date -u +%FT%TZ) $*" | tee -a "$WORK/logs/timeline.txt"; }

[ -f "$WORK/demos/LiftBarrier/manifest.json" ] || { stamp demos;
  $CLSDP demos --task LiftBarrier --num 100 --workers 2 --camera-height 128 --camera-width 128 --out "$WORK/demos" \
    > "$WORK/logs/demos.log" 2>&1; }
[ -d "$DATA" ] || { stamp dataset;
  $CLSDP data build --demos "$WORK/demos/LiftBarrier" --out "$DATA" --image-size 64 --val-ratio 0.1; }

stamp "stage 1 (both agents)"
for agent in 0 1; do
  $CLSDP train contextualizer --method clsdp --dataset "$DATA" --out "$WORK/stage1" --agent "$agent" --seed 0 \
    --resume > "$WORK/logs/stage1_agent$agent.log" 2>&1 &
done
wait

# stage2 NAME BATCH STEPS LR EVAL_EVERY: agent 0's action-expert on the shared contextualizers.
stage2() {
  local name=$1 batch=$2 steps=$3 lr=$4 every=$5
  $CLSDP train action-expert --method clsdp --dataset "$DATA" --out "$WORK/$name" --contextualizer-run "$WORK/stage1" \
    --agent 0 --seed 0 --resume \
    --batch-size "$batch" --steps "$steps" --lr "$lr" --eval-every "$every" --checkpoint-every "$every" \
    > "$WORK/logs/$name.log" 2>&1
  stamp "$name finished"
}
stamp "stage 2: ref, b64_4k"
stage2 ref 32 8000 3e-4 1000 & stage2 b64_4k 64 4000 3e-4 500 & wait
stamp "stage 2: b32_4k, b64_4k_lr6"
stage2 b32_4k 32 4000 3e-4 1000 & stage2 b64_4k_lr6 64 4000 6e-4 500 & wait
stamp done

runs=(ref b32_4k b64_4k b64_4k_lr6)
for name in "${runs[@]}"; do
  mkdir -p "$OUT/metrics/$name"
  cp "$WORK/$name/agent0/action-expert/metrics.jsonl" "$OUT/metrics/$name/metrics.jsonl"
done
$CLSDP diagnose curves --runs "${runs[@]/#/$WORK/}" --out "$OUT/curves"
cp "$WORK/logs/timeline.txt" "$OUT/timeline.txt"
