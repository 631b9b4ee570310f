#!/usr/bin/env bash
# One cell of the cpu benchmark and its open-loop check: `bash scripts/benchmark_cell.sh TASK METHOD`
# runs (or resumes) `clsdp benchmark --config cpu --tasks TASK --methods METHOD` (results file in
# docs/results/benchmark_cpu/TASK_METHOD.json), then the trained run's open-loop error on 10 training
# and 10 validation episodes, DDIM-10 as deployed and DDPM-100, into
# docs/results/benchmark_cpu/open_loop/TASK/METHOD/. Needs the run under outputs/benchmark_cpu/runs/.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -eq 2 ] || { echo "usage: bash scripts/benchmark_cell.sh TASK METHOD" >&2; exit 2; }
task=$1 method=$2
CLSDP=${CLSDP:-.venv/bin/clsdp}
OUT=outputs/benchmark_cpu
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1}
$CLSDP benchmark --config cpu --tasks "$task" --methods "$method"
$CLSDP diagnose open-loop --checkpoint "$OUT/runs/$task/$method" --dataset "$OUT/data/$task.zarr" \
  --samplers default ddpm --episodes 10 --out "docs/results/benchmark_cpu/open_loop/$task/$method" 2>&1 | tail -4
