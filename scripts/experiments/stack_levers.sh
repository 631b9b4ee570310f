#!/usr/bin/env bash
# Stacking levers on the state-only test bed (docs/learning.md "The stacking tasks"), one change at a time:
# each lever trains state_dp on the same 150 paced demos and is judged on the same 50 validation seeds,
# paired by seed, for every training seed in SEEDS.
#   bash scripts/experiments/stack_levers.sh [TASK]          (default TwoRobotsStackCube)
# A lever is TAG:STEPS:OVERRIDES (LEVERS overrides the list; OVERRIDES space-separated, commas in the list;
# "base:4000:" is the paced expert's recipe unchanged). SEEDS are the training seeds (default 0; seed s > 0
# runs as TAG_seed<s>). BASELINE (default pacing_after, the run of scripts/experiments/stack_pacing.sh; empty:
# none) is set first beside the levers of each seed. Writes docs/learning/state_only/TASK_<tag>_* and
# docs/learning/NAME/TASK.md (NAME default stack_levers; with several seeds, the levers pooled over them:
# `report compare --arms`). Resumable. ~8 min a lever and seed on 2 idle cores
# (30 on a loaded machine).
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-TwoRobotsStackCube}
DATA=${DATA:-outputs/stack_pacing/after/$TASK.zarr}
LEVERS=${LEVERS:-"steps16k:16000: h16:4000:action_expert.dims.horizon=16,action_expert.dims.n_action_steps=8,contextualizer.dims.horizon=16,contextualizer.dims.n_action_steps=8"}
SEEDS=${SEEDS:-0}
BASELINE=${BASELINE-pacing_after}
OUT=docs/learning/${NAME:-stack_levers}
mkdir -p "$OUT"
results=()
for seed in $SEEDS; do
  suffix=; [ "$seed" = 0 ] || suffix=_seed$seed
  [ -z "$BASELINE" ] || results+=(docs/learning/state_only/"$TASK"_"$BASELINE"${suffix}_state_dp.json)
  for lever in $LEVERS; do
    IFS=: read -r tag steps overrides <<< "$lever"
    DATA=$DATA TAG=_$tag$suffix SEED=$seed SPLIT=val EPISODES=50 STEPS=$steps OVERRIDES="${overrides//,/ }" \
      bash scripts/experiments/state_only.sh "$TASK"
    results+=(docs/learning/state_only/"$TASK"_"$tag"${suffix}_state_dp.json)
  done
done
arms=$(wc -w <<< "$LEVERS"); [ -z "$BASELINE" ] || arms=$((arms + 1))  # files per training seed
pooled=(); (( $(wc -w <<< "$SEEDS") > 1 && arms > 1 )) && pooled=(--arms "$arms")
.venv/bin/clsdp report compare --results "${results[@]}" --out "$OUT/$TASK" "${pooled[@]}"
