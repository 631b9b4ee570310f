#!/usr/bin/env bash
# Wall time of whole benchmark cells, a baseline commit against this checkout, on one machine in one run:
#   bash scripts/experiments/cell_speed.sh [TASK] [METHOD]      (default: LiftBarrier clsdp)
# Each side runs `clsdp benchmark --config benchmarks/speed/TASK.json --methods METHOD` (the cpu
# benchmark's recipe for TASK, evaluated on the validation seeds) from demos to the results file,
# under outputs/cell_speed/<side>/; the baseline side runs the package of commit BASELINE (a git
# worktree, PYTHONPATH); SIDES says which sides run, in that order. The success rates (paired by seed)
# go to docs/results/cell_speed/TASK_METHOD.md (`clsdp report compare`), both results files
# (TASK_METHOD_<side>.json) and both timelines beside it.
# Resumable like the benchmark. One LiftBarrier CLS-DP side took 31-33 min here (docs/results/cell_speed/, 2026-12-25).
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-LiftBarrier}
METHOD=${2:-clsdp}
BASELINE=${BASELINE:-18378dc}
SIDES=${SIDES:-"baseline current"}
ROOT=outputs/cell_speed
OUT=docs/results/cell_speed
export OMP_NUM_THREADS=1
mkdir -p "$ROOT" "$OUT"
[ -d "$ROOT/baseline_tree" ] || git worktree add --detach "$ROOT/baseline_tree" "$BASELINE"
for side in $SIDES; do
  src=src; [ "$side" = baseline ] && src="$ROOT/baseline_tree/src"
  PYTHONPATH="$PWD/$src" .venv/bin/python -m clsdp.cli benchmark --config "benchmarks/speed/$TASK.json" \
    --methods "$METHOD" --root "$ROOT/$side"
done
results=()
for side in $SIDES; do  # the results files are committed beside the comparison, which reads them there
  cp "$ROOT/$side/outputs/speed_$TASK/results/${TASK}_$METHOD.json" "$OUT/${TASK}_${METHOD}_$side.json"
  results+=("$OUT/${TASK}_${METHOD}_$side.json")
done
.venv/bin/clsdp report compare --results "${results[@]}" --out "$OUT/${TASK}_$METHOD"
for side in $SIDES; do
  echo "## $side"; cat "$ROOT/$side/outputs/speed_$TASK/results/timeline.txt"
done > "$OUT/${TASK}_${METHOD}_timelines.txt"
