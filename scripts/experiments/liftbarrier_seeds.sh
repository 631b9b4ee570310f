#!/usr/bin/env bash
# Is CLS-DP's LiftBarrier result above w/o CLS's more than training variation? Trains every method of
# METHODS again with each seed of SEEDS (`clsdp benchmark --training-seed N`: the benchmark's demos,
# dataset, recipe and evaluation seeds; runs in outputs/benchmark_cpu/runs/LiftBarrier/<method>_seed<N>,
# results in docs/results/benchmark_cpu_seed<N>/), then compares those trainings with the benchmark's
# own cells (seed 0) in docs/results/liftbarrier_seeds.{md,json} (`clsdp report seeds`).
# Resumable like the benchmark: run it again and it goes on where it stopped. The hours each seed takes:
#   clsdp benchmark --config cpu --tasks LiftBarrier --methods clsdp wo_cls --training-seed 1 --plan
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
SEEDS=${SEEDS:-"1 2"}
METHODS=${METHODS:-"clsdp wo_cls"}
export OMP_NUM_THREADS=1
results=()
for method in $METHODS; do results+=("docs/results/benchmark_cpu/LiftBarrier_$method.json"); done
for seed in $SEEDS; do
  # shellcheck disable=SC2086  # METHODS is a word list
  $CLSDP benchmark --config cpu --tasks LiftBarrier --methods $METHODS --training-seed "$seed"
  for method in $METHODS; do results+=("docs/results/benchmark_cpu_seed$seed/LiftBarrier_$method.json"); done
done
$CLSDP report seeds --results "${results[@]}" --out docs/results/liftbarrier_seeds
