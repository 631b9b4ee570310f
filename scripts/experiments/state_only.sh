#!/usr/bin/env bash
# The state-only diagnostic (docs/learning.md): own qpos + the objects' privileged poses instead of
# the image, STEPS per agent side by side, evaluated on the first EPISODES held-out seeds:
#   bash scripts/experiments/state_only.sh [TASK]       (default LiftBarrier)
# LiftBarrier reads the comparison's dataset (scripts/liftbarrier_cpu.sh), the other tasks the
# benchmark's (`clsdp benchmark --config cpu`). Does a policy that sees the exact object poses learn
# the task from these demos? If it does and the image policies do not, perception is the bottleneck.
# Writes docs/learning/state_only/TASK_* (TASK${TAG}_* with TAG set, e.g. TAG=_16k STEPS=16000: a
# variant beside the first run, in its own run folder). SPLIT=val evaluates on the validation seeds (the
# split every recipe choice is made on; default eval, the split of the first committed runs). OVERRIDES are
# `clsdp train --override` values (a recipe lever, e.g. OVERRIDES="stage2.lr=1e-4"); SEED the training seed (0).
# LiftBarrier: ~10 min.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
TASK=${1:-LiftBarrier}
if [ "$TASK" = LiftBarrier ]; then DEFAULT_DATA=outputs/liftbarrier_cpu/LiftBarrier.zarr
else DEFAULT_DATA=outputs/benchmark_cpu/data/$TASK.zarr; fi
DATA=${DATA:-$DEFAULT_DATA}
STEPS=${STEPS:-2000}
EPISODES=${EPISODES:-20}
WORKERS=${WORKERS:-2}
TAG=${TAG:-}
SPLIT=${SPLIT:-eval}
OVERRIDES=${OVERRIDES:-}
SEED=${SEED:-0}
RUN=outputs/experiments/state_only/$TASK$TAG
OUT=docs/learning/state_only
export OMP_NUM_THREADS=1
agents=$($CLSDP tasks | awk -v task="$TASK" '$1 == task {print $3}')
[ -n "$agents" ] || { echo "state_only.sh: unknown task '$TASK' (see \`clsdp tasks\`)" >&2; exit 2; }
mkdir -p "$RUN" "$OUT"
for agent in $(seq 0 $((agents - 1))); do  # WORKERS agents at a time, one core each
  $CLSDP train action-expert --method state_dp --dataset "$DATA" --out "$RUN" --agent "$agent" --steps "$STEPS" \
    --seed "$SEED" --resume ${OVERRIDES:+--override $OVERRIDES} > "$RUN/agent$agent.log" 2>&1 &
  if (( (agent + 1) % WORKERS == 0 )); then wait; fi
done
wait
[ -f "$OUT/${TASK}${TAG}_state_dp.json" ] || $CLSDP eval --task "$TASK" --method state_dp --checkpoint "$RUN" \
  --episodes "$EPISODES" --seed-split "$SPLIT" --workers "$WORKERS" --camera-height 128 --camera-width 128 \
  --out "$OUT/${TASK}${TAG}_state_dp.json" 2>&1 | tail -1
$CLSDP diagnose curves --runs "$RUN" --out "$OUT/${TASK}${TAG}_learning_curves"
