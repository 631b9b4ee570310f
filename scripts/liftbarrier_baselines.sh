#!/usr/bin/env bash
# Every method on LiftBarrier as benchmark cells (the other baselines: DP3, Dense Policy, GauDP-lite;
# LargeDP; and the main table's CLS-DP, w/o CLS and DP again), beside the learning issue's
# comparison (scripts/liftbarrier_cpu.sh): the same 100 demos (copied from its output folder when it
# is there; otherwise recorded again from the same seeds), the same cpu recipe, the same 100 held-out
# evaluation seeds. Each method is one `clsdp benchmark --config cpu --tasks LiftBarrier` cell
# (resumable; its results file lands in docs/results/benchmark_cpu/), then its open-loop error on
# 10 training and 10 validation episodes (both by scripts/benchmark_cell.sh), then one report over the LiftBarrier cells:
# docs/results/liftbarrier_all_report.{md,json,png}.
#
# METHODS="dense_2d dp3_xyz" bash scripts/liftbarrier_baselines.sh runs only those, in that order.
# Hours per method on a 2-core CPU: `clsdp benchmark --config cpu --tasks LiftBarrier --plan`.
set -euo pipefail
cd "$(dirname "$0")/.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
OUT=outputs/benchmark_cpu
METHODS=${METHODS:-"gaudp_lite_global dense_2d dp3_xyz gaudp_lite_local dense_3d large_dp dp3_xyzrgb clsdp wo_cls dp"}
export OMP_NUM_THREADS=1

if [ -f outputs/liftbarrier_cpu/demos/LiftBarrier/manifest.json ] && [ ! -e "$OUT/demos/LiftBarrier" ]; then
  mkdir -p "$OUT/demos" && cp -r outputs/liftbarrier_cpu/demos/LiftBarrier "$OUT/demos/"
fi

for method in $METHODS; do
  CLSDP=$CLSDP bash scripts/benchmark_cell.sh LiftBarrier "$method"
done

$CLSDP report --results docs/results/benchmark_cpu/LiftBarrier_*.json --out docs/results/liftbarrier_all_report \
  --allow-incomplete  # the committed cells predate the provenance rule (docs/results/README.md)
