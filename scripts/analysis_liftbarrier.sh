#!/usr/bin/env bash
# The paper's two analyses on the LiftBarrier runs of scripts/liftbarrier_cpu.sh (run that first):
# Integrated Gradients maps along one held-out rollout (CLS-DP and "w/o CLS", methods down; set
# METHODS="clsdp" to draw only the runs you have), and the CLS-DP prior's text-vs-image attention;
# then the report with the attention section. Minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
CLSDP=.venv/bin/clsdp
OUT=${OUT:-outputs/liftbarrier_cpu}
CAM=(--camera-height 128 --camera-width 128)
read -r -a METHODS <<< "${METHODS:-clsdp wo_cls}"
RUNS=(); for m in "${METHODS[@]}"; do RUNS+=("$OUT/$m"); done
export OMP_NUM_THREADS=2
for agent in 0 1; do
  $CLSDP analyze attribution --task LiftBarrier --checkpoint "${RUNS[@]}" --method "${METHODS[@]}" \
    --steps 0 30 60 90 --agent "$agent" "${CAM[@]}" --out "docs/analysis/attribution_LiftBarrier_agent$agent"
done
# The attention reads the committed export of $OUT/clsdp (pretrained/README.md), so it reruns without training.
$CLSDP analyze attention --task LiftBarrier --checkpoint pretrained/LiftBarrier_clsdp "${CAM[@]}" --seeds 20 --instructions 20 \
  --out docs/analysis/attention_LiftBarrier
$CLSDP report --results docs/results/liftbarrier_cpu --out docs/results/liftbarrier_cpu_report \
  --attention docs/analysis/attention_LiftBarrier/attention.json --allow-incomplete
