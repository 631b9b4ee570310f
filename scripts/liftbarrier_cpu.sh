#!/usr/bin/env bash
# The cpu-preset LiftBarrier comparison: CLS-DP vs Ours w/o CLS vs centralized DP, same demos,
# same recipe (clsdp.config.cpu_preset), the same 100 held-out evaluation seeds (1000000..1000099,
# held-out instructions, DDIM-10 as deployed). About two hours on a 2-core CPU.
#
# Every step is skipped when its output is complete, and training resumes from its last
# checkpoint, so a killed run continues where it stopped. Per-agent trainings run side by side,
# one process (one thread) per core. Writes docs/results/liftbarrier_cpu/ (results files,
# open-loop figures, learning curves, every run's metrics.jsonl) and docs/results/liftbarrier_cpu_report.{md,json,png}.
#
# METHODS="clsdp wo_cls" bash scripts/liftbarrier_cpu.sh runs only those methods, in that order
# (the curves and the report still cover every method's committed files); a method whose results
# file exists is trained (or resumed) but not evaluated again: delete the file to re-evaluate it.
set -euo pipefail
cd "$(dirname "$0")/.."
CLSDP=.venv/bin/clsdp
OUT=${OUT:-outputs/liftbarrier_cpu}
RESULTS=${RESULTS:-docs/results/liftbarrier_cpu}
DATA="$OUT/LiftBarrier.zarr"
CAM=(--camera-height 128 --camera-width 128)
METHODS=${METHODS:-"wo_cls clsdp dp"}
export OMP_NUM_THREADS=1
mkdir -p "$OUT/logs" "$RESULTS"
stamp() { echo "$(date -u +%FT%TZ) $*" | tee -a "$OUT/logs/timeline.txt"; }

# Per-agent trainings in parallel (one per core); `train <method> <stage> [extra args]`.
train_agents() {
  local method=$1 stage=$2; shift 2
  for agent in 0 1; do
    $CLSDP train "$stage" --method "$method" --dataset "$DATA" --out "$OUT/$method" --agent "$agent" \
      --seed 0 --resume "$@" > "$OUT/logs/${method}_${stage}_agent${agent}.log" 2>&1 &
  done
  wait
}

evaluate() {
  local method=$1 file="$RESULTS/LiftBarrier_$1.json"
  [ -f "$file" ] && return
  $CLSDP eval --task LiftBarrier --method "$method" --checkpoint "$OUT/$method" --episodes 100 --workers 2 \
    "${CAM[@]}" --out "$file" --video-episodes 0 2>&1 | tail -1
}

diagnose() {
  local method=$1
  $CLSDP diagnose open-loop --checkpoint "$OUT/$method" --dataset "$DATA" --samplers default ddpm \
    --episodes 10 --out "$RESULTS/open_loop/$method" 2>&1 | grep rad || true
}

stamp "demos"
$CLSDP demos --task LiftBarrier --num 100 --workers 2 --out "$OUT/demos" "${CAM[@]}" > "$OUT/logs/demos.log" 2>&1
stamp "dataset"
[ -d "$DATA" ] || $CLSDP data build --demos "$OUT/demos/LiftBarrier" --out "$DATA" --image-size 64 --val-ratio 0.1

run_wo_cls() {
  stamp "w/o CLS: stage 2 (both agents)"
  train_agents wo_cls action-expert
  stamp "w/o CLS: evaluation"
  evaluate wo_cls
  diagnose wo_cls
}

run_clsdp() {
  stamp "CLS-DP: stage 1 (both agents)"
  train_agents clsdp contextualizer --eval-every 250
  stamp "CLS-DP: stage 2 (both agents)"
  train_agents clsdp action-expert
  stamp "CLS-DP: evaluation"
  evaluate clsdp
  diagnose clsdp
}

run_dp() {
  stamp "DP: training (one centralized policy, both cores)"
  OMP_NUM_THREADS=2 $CLSDP train action-expert --method dp --dataset "$DATA" --out "$OUT/dp" --seed 0 --resume \
    > "$OUT/logs/dp_action-expert.log" 2>&1
  stamp "DP: evaluation"
  evaluate dp
  diagnose dp
}

stamp "methods: $METHODS"
for method in $METHODS; do "run_$method"; done

stamp "report"
for f in "$OUT"/*/*/*/metrics.jsonl; do  # every run's logged training and validation scalars
  rel=${f#"$OUT"/}; mkdir -p "$RESULTS/metrics/$(dirname "$rel")"; cp "$f" "$RESULTS/metrics/$rel"
done
$CLSDP diagnose curves --runs "$RESULTS/metrics/clsdp" "$RESULTS/metrics/wo_cls" "$RESULTS/metrics/dp" \
  --out "$RESULTS/learning_curves"
$CLSDP report --results "$RESULTS" --out docs/results/liftbarrier_cpu_report --allow-incomplete  # committed cells predate the provenance rule
stamp "done"
cat "$OUT/logs/timeline.txt" >> "$RESULTS/timeline.txt"  # every run's timeline, appended
