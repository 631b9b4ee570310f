#!/usr/bin/env bash
# Stacking lever 1, the expert's pacing (docs/learning.md "The stacking tasks"): the state-only policy
# (scripts/experiments/state_only.sh: own joints + exact object poses, 4000 steps per agent) on 150 demos
# of the expert before the pacing change (commit BEFORE) and after it (commit AFTER), each side run by its
# commit's package (a git worktree under outputs/snapshots/), same demo seeds, judged on the same 50
# validation seeds, paired by seed:
#   bash scripts/experiments/stack_pacing.sh [TASK]        (default TwoRobotsStackCube)
# Writes docs/learning/state_only/TASK_pacing_{before,after}_* and docs/learning/stack_pacing/TASK.md
# (the paired comparison). Resumable (finished demos, stores, runs and results are kept). ~45 min a side.
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-TwoRobotsStackCube}
BEFORE=${BEFORE:-c016a99}
AFTER=${AFTER:-HEAD}
WORK=outputs/stack_pacing
OUT=docs/learning/stack_pacing
export OMP_NUM_THREADS=1
mkdir -p outputs/snapshots "$OUT" "$WORK"
for side in ${SIDES:-after before}; do
  rev=$BEFORE; [ "$side" = after ] && rev=$AFTER
  rev=$(git rev-parse --short "$rev")
  tree=outputs/snapshots/$rev
  [ -d "$tree" ] || git worktree add --detach "$tree" "$rev"
  clsdp=(env PYTHONPATH="$PWD/$tree/src" .venv/bin/python -m clsdp.cli)
  demos=$WORK/$side/demos
  [ -f "$demos/$TASK/manifest.json" ] || "${clsdp[@]}" demos --task "$TASK" --num 150 --workers 2 \
    --camera-height 128 --camera-width 128 --out "$demos" > "$WORK/${side}_demos.log" 2>&1
  data=$WORK/$side/$TASK.zarr
  [ -d "$data" ] || "${clsdp[@]}" data build --demos "$demos/$TASK" --out "$data" --image-size 64 --val-ratio 0.1
  CLSDP="${clsdp[*]}" DATA=$data TAG=_pacing_$side SPLIT=val EPISODES=50 STEPS=4000 \
    bash scripts/experiments/state_only.sh "$TASK"
done
.venv/bin/clsdp report compare --results docs/learning/state_only/"$TASK"_pacing_{before,after}_state_dp.json \
  --out "$OUT/$TASK"
