#!/usr/bin/env bash
# Stacking lever: a change of the expert or of its demos (docs/learning.md "The stacking tasks", docs/tasks.md).
# The state-only test bed (scripts/experiments/state_only.sh, 4000 steps per agent) on 150 demos of the expert
# at commit EXPERT, made by that commit's package (scripts/experiments/expert_data.sh; DEMO_ARGS are extra
# `clsdp demos` options, e.g. DART noise), against the runs tagged BASELINE (default base: the paced expert's
# runs of scripts/experiments/stack_levers.sh; same recipe), on the same 50 validation seeds, paired by seed,
# for every training seed in SEEDS:
#   EXPERT=39592c0 TAG=cue bash scripts/experiments/stack_expert.sh [TASK]   (the hand-over on a visible cue)
#   EXPERT=74468ef TAG=async bash scripts/experiments/stack_expert.sh        (arms on their own scripts)
#   EXPERT=1a358fb TAG=dart DEMO_ARGS="--action-noise 0.01" BASELINE=async bash scripts/experiments/stack_expert.sh
#   EXPERT=74468ef TAG=async BASELINE=none SEEDS="0 1" bash scripts/experiments/stack_expert.sh ThreeRobotsStackCube
# TASK defaults to TwoRobotsStackCube. BASELINE=none: no runs to pair with (a task's first test-bed runs); the
# comparison then sets the trainings of TAG side by side. Writes outputs/stack_TAG/ (demos, dataset),
# docs/learning/stack_TAG/demos_manifest.json (demos_manifest_TASK.json for another task),
# docs/learning/state_only/TASK_TAG[_seed<s>]_* and docs/learning/stack_TAG/TASK.md. Resumable.
# ~18 min of demos, then ~8 min a training seed on 2 idle cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-TwoRobotsStackCube}
: "${EXPERT:?set EXPERT to the commit of the expert under test}" "${TAG:?set TAG, the name of the lever}"
SEEDS=${SEEDS:-0 1 2 3}
BASELINE=${BASELINE:-base}
OUT=docs/learning/stack_$TAG
export OMP_NUM_THREADS=1
source scripts/experiments/expert_data.sh
mkdir -p "$OUT"
read -r -a demo_args <<< "${DEMO_ARGS:-}"
expert_data "$EXPERT" "outputs/stack_$TAG" "$TASK" "${demo_args[@]}"  # sets clsdp and data
manifest=demos_manifest.json; [ "$TASK" = TwoRobotsStackCube ] || manifest=demos_manifest_$TASK.json
cp "outputs/stack_$TAG/demos/$TASK/manifest.json" "$OUT/$manifest"  # kept and failed demo seeds
results=()
for seed in $SEEDS; do
  suffix=; [ "$seed" = 0 ] || suffix=_seed$seed
  CLSDP="${clsdp[*]}" DATA=$data TAG=_$TAG$suffix SEED=$seed SPLIT=val EPISODES=50 STEPS=4000 \
    bash scripts/experiments/state_only.sh "$TASK"
  if [ "$BASELINE" = none ]; then results+=(docs/learning/state_only/"$TASK"_$TAG${suffix}_state_dp.json)
  else results+=(docs/learning/state_only/"$TASK"_{$BASELINE,$TAG}${suffix}_state_dp.json); fi
done
arms=(--arms 2); [ "$BASELINE" = none ] && arms=()
.venv/bin/clsdp report compare --results "${results[@]}" --out "$OUT/$TASK" "${arms[@]}"
