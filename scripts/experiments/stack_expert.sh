#!/usr/bin/env bash
# Stacking lever: a change of the expert (docs/learning.md "The stacking tasks", docs/tasks.md). The state-only
# test bed (scripts/experiments/state_only.sh, 4000 steps per agent) on 150 demos of the expert at commit EXPERT,
# run by that commit's package (a git worktree under outputs/snapshots/), against the paced expert's runs of
# scripts/experiments/stack_levers.sh (tag _base, same demo seeds, same recipe), on the same 50 validation seeds,
# paired by seed, for every training seed in SEEDS:
#   EXPERT=39592c0 TAG=cue bash scripts/experiments/stack_expert.sh [TASK]   (the hand-over on a visible cue)
#   EXPERT=<commit> TAG=async bash scripts/experiments/stack_expert.sh       (arms on their own scripts)
# TASK defaults to TwoRobotsStackCube. Writes outputs/stack_TAG/ (demos, dataset),
# docs/learning/state_only/TASK_TAG[_seed<s>]_* and docs/learning/stack_TAG/TASK.md. Resumable.
# ~18 min of demos, then ~8 min a training seed on 2 idle cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-TwoRobotsStackCube}
: "${EXPERT:?set EXPERT to the commit of the expert under test}" "${TAG:?set TAG, the name of the lever}"
SEEDS=${SEEDS:-0 1 2 3}
WORK=outputs/stack_$TAG
OUT=docs/learning/stack_$TAG
export OMP_NUM_THREADS=1
mkdir -p outputs/snapshots "$OUT" "$WORK"
rev=$(git rev-parse --short "$EXPERT")
tree=outputs/snapshots/$rev
[ -d "$tree" ] || git worktree add --detach "$tree" "$rev"
clsdp=(env PYTHONPATH="$PWD/$tree/src" .venv/bin/python -m clsdp.cli)
demos=$WORK/demos
[ -f "$demos/$TASK/manifest.json" ] || "${clsdp[@]}" demos --task "$TASK" --num 150 --workers 2 \
  --camera-height 128 --camera-width 128 --out "$demos" > "$WORK/demos.log" 2>&1
data=$WORK/$TASK.zarr
[ -d "$data" ] || "${clsdp[@]}" data build --demos "$demos/$TASK" --out "$data" --image-size 64 --val-ratio 0.1
results=()
for seed in $SEEDS; do
  suffix=; [ "$seed" = 0 ] || suffix=_seed$seed
  CLSDP="${clsdp[*]}" DATA=$data TAG=_$TAG$suffix SEED=$seed SPLIT=val EPISODES=50 STEPS=4000 \
    bash scripts/experiments/state_only.sh "$TASK"
  results+=(docs/learning/state_only/"$TASK"_{base,$TAG}${suffix}_state_dp.json)
done
.venv/bin/clsdp report compare --results "${results[@]}" --out "$OUT/$TASK" --arms 2
