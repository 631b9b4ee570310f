#!/usr/bin/env bash
# Does the evaluation fix (every episode from a rebuilt scene, clsdp.envs.episode.reset_episode) move
# the LiftBarrier figures, or do two trainings of one recipe differ? The shipped team
# (pretrained/LiftBarrier_clsdp, the comparison's CLS-DP run: 96 % before the fix, in
# docs/results/liftbarrier_cpu/LiftBarrier_clsdp.json) evaluated again on the same 100 held-out seeds
# with today's rollout; compare with the benchmark's retraining of the same recipe
# (docs/results/benchmark_cpu_unshifted_z/LiftBarrier_clsdp.json, evaluated after the fix).
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=${CLSDP:-.venv/bin/clsdp}
OUT=docs/learning/rebuilt_scene
mkdir -p "$OUT"
export OMP_NUM_THREADS=1
[ -f "$OUT/LiftBarrier_clsdp.json" ] || $CLSDP eval --task LiftBarrier --method clsdp \
  --checkpoint pretrained/LiftBarrier_clsdp --episodes 100 --workers 2 --camera-height 128 --camera-width 128 \
  --out "$OUT/LiftBarrier_clsdp.json" 2>&1 | tail -1
$CLSDP report --results "$OUT/LiftBarrier_clsdp.json" --out "$OUT/report" --allow-incomplete  # the committed file predates the provenance rule
