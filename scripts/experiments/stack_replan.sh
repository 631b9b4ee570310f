#!/usr/bin/env bash
# Stacking lever: re-plan more often (docs/learning.md "The stacking tasks"). An evaluation-time lever: each
# trained state-only run of the test bed (scripts/experiments/stack_levers.sh, tag RUNS, default _base: the
# preset's chunk of 8 with 6 executed) is evaluated again executing only K actions of each chunk
# (`clsdp eval --n-action-steps K`), on the same 50 validation seeds, so every training is paired with itself.
#   bash scripts/experiments/stack_replan.sh [TASK]          (default TwoRobotsStackCube)
# SEEDS: the trainings (default 0 1 2 3), KS the executed lengths (default 2). Writes
# docs/learning/state_only/TASK_<run>_exec<K>[_seed<s>]_state_dp.json and docs/learning/stack_replan/TASK.md
# (every run beside its re-planning twin, and pooled over the trainings). Resumable. ~6 min an evaluation on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
TASK=${1:-TwoRobotsStackCube}
RUNS=${RUNS:-base}
SEEDS=${SEEDS:-0 1 2 3}
KS=${KS:-2}
OUT=docs/learning/stack_replan
export OMP_NUM_THREADS=1
mkdir -p "$OUT"
results=()
for seed in $SEEDS; do
  suffix=; [ "$seed" = 0 ] || suffix=_seed$seed
  run=outputs/experiments/state_only/${TASK}_$RUNS$suffix
  results+=(docs/learning/state_only/"$TASK"_"$RUNS"${suffix}_state_dp.json)
  for k in $KS; do
    file=docs/learning/state_only/${TASK}_${RUNS}_exec$k${suffix}_state_dp.json
    [ -f "$file" ] || $CLSDP eval --task "$TASK" --method state_dp --checkpoint "$run" --episodes 50 --seed-split val \
      --workers 2 --camera-height 128 --camera-width 128 --n-action-steps "$k" --out "$file" 2>&1 | tail -1
    results+=("$file")
  done
done
arms=$(( 1 + $(wc -w <<< "$KS") ))
$CLSDP report compare --results "${results[@]}" --out "$OUT/$TASK" --arms "$arms"
