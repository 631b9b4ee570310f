#!/usr/bin/env bash
# Stacking levers on the state-only test bed (docs/learning.md "The stacking tasks"), one change at a time
# against the paced expert's run (scripts/experiments/stack_pacing.sh, tag _pacing_after: 4000 steps, the
# preset's chunk): each lever trains state_dp on the same 150 demos and is judged on the same 50 validation
# seeds, paired by seed.
#   bash scripts/experiments/stack_levers.sh [TASK]          (default TwoRobotsStackCube)
# A lever is TAG:STEPS:OVERRIDES (LEVERS overrides the list; OVERRIDES space-separated, commas in the list).
# Writes docs/learning/state_only/TASK_<tag>_* and docs/learning/stack_levers/TASK.md (every lever beside
# the baseline). Resumable. ~30 min a lever on 2 cores (the failed episodes run the whole horizon).
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-TwoRobotsStackCube}
DATA=${DATA:-outputs/stack_pacing/after/$TASK.zarr}
LEVERS=${LEVERS:-"steps16k:16000: h16:4000:action_expert.dims.horizon=16,action_expert.dims.n_action_steps=8,contextualizer.dims.horizon=16,contextualizer.dims.n_action_steps=8"}
OUT=docs/learning/stack_levers
mkdir -p "$OUT"
results=(docs/learning/state_only/"$TASK"_pacing_after_state_dp.json)
for lever in $LEVERS; do
  IFS=: read -r tag steps overrides <<< "$lever"
  DATA=$DATA TAG=_$tag SPLIT=val EPISODES=50 STEPS=$steps OVERRIDES="${overrides//,/ }" \
    bash scripts/experiments/state_only.sh "$TASK"
  results+=(docs/learning/state_only/"$TASK"_"$tag"_state_dp.json)
done
.venv/bin/clsdp report compare --results "${results[@]}" --out "$OUT/$TASK"
