#!/usr/bin/env bash
# Stacking lever 1, the expert's pacing (docs/learning.md "The stacking tasks"): the state-only policy
# (scripts/experiments/state_only.sh: own joints + exact object poses, 4000 steps per agent) on 150 demos
# of the expert before the pacing change (commit BEFORE) and after it (commit AFTER), each side run by its
# commit's package (a git worktree under outputs/snapshots/), same demo seeds, judged on the same 50
# validation seeds, paired by seed; two trainings a side (training seeds 0 and 1, SEEDS):
#   bash scripts/experiments/stack_pacing.sh [TASK]        (default TwoRobotsStackCube)
# Writes docs/learning/state_only/TASK_pacing_{before,after}[_seed1]_* and docs/learning/stack_pacing/TASK.md
# (the paired comparison). Resumable (finished demos, stores, runs and results are kept). ~45 min a side.
# AFTER is the commit of the pacing change; the committed run's after side ran the package of 5de0723
# (its expert is 7655345's; the two commits differ in a script only).
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-TwoRobotsStackCube}
BEFORE=${BEFORE:-c016a99}
AFTER=${AFTER:-7655345}
SEEDS=${SEEDS:-0 1}
WORK=outputs/stack_pacing
OUT=docs/learning/stack_pacing
export OMP_NUM_THREADS=1
source scripts/experiments/expert_data.sh
mkdir -p "$OUT"
for side in ${SIDES:-after before}; do
  rev=$BEFORE; [ "$side" = after ] && rev=$AFTER
  expert_data "$rev" "$WORK/$side" "$TASK"  # sets clsdp and data
  for seed in $SEEDS; do
    tag=_pacing_$side; [ "$seed" = 0 ] || tag=${tag}_seed$seed
    CLSDP="${clsdp[*]}" DATA=$data TAG=$tag SEED=$seed SPLIT=val EPISODES=50 STEPS=4000 \
      bash scripts/experiments/state_only.sh "$TASK"
  done
done
results=()
for seed in $SEEDS; do
  suffix=; [ "$seed" = 0 ] || suffix=_seed$seed
  results+=(docs/learning/state_only/"$TASK"_pacing_{before,after}${suffix}_state_dp.json)
done
.venv/bin/clsdp report compare --results "${results[@]}" --out "$OUT/$TASK"
