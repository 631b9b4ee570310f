#!/usr/bin/env bash
# Is one method's result on a task above another's more than training variation?
#   bash scripts/experiments/training_seeds.sh TASK        (default LiftBarrier)
# Trains every method of METHODS again with each seed of SEEDS (`clsdp benchmark --training-seed N`:
# the benchmark's demos, dataset, recipe and evaluation seeds; runs in
# outputs/benchmark_cpu/runs/<task>/<method>_seed<N>, results in docs/results/benchmark_cpu_seed<N>/),
# then compares those trainings with the benchmark's own cells (seed 0) in
# docs/results/training_seeds/<task>.{md,json} (`clsdp report seeds`).
# Resumable like the benchmark: run it again and it goes on where it stopped. The hours each seed takes:
#   clsdp benchmark --config cpu --tasks TASK --methods clsdp wo_cls --training-seed 1 --plan
set -euo pipefail
cd "$(dirname "$0")/../.."
TASK=${1:-LiftBarrier}
CLSDP=${CLSDP:-.venv/bin/clsdp}
SEEDS=${SEEDS:-"1 2"}
METHODS=${METHODS:-"clsdp wo_cls"}
export OMP_NUM_THREADS=1
results=()
for method in $METHODS; do results+=("docs/results/benchmark_cpu/${TASK}_$method.json"); done
for seed in $SEEDS; do
  # shellcheck disable=SC2086  # METHODS is a word list
  $CLSDP benchmark --config cpu --tasks "$TASK" --methods $METHODS --training-seed "$seed"
  for method in $METHODS; do results+=("docs/results/benchmark_cpu_seed$seed/${TASK}_$method.json"); done
done
mkdir -p docs/results/training_seeds
$CLSDP report seeds --results "${results[@]}" --out "docs/results/training_seeds/$TASK"
