#!/usr/bin/env bash
# Deployment sampler in closed loop (docs/learning.md): the comparison's trained "w/o CLS" team
# (scripts/liftbarrier_cpu.sh) evaluated with DDIM-10 (its default) and DDPM-100 on the same first
# 20 held-out seeds. Writes docs/learning/sampler_closed_loop/. ~10 min on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/../.."
CLSDP=.venv/bin/clsdp
RUN=${RUN:-outputs/liftbarrier_cpu/wo_cls}
OUT=docs/learning/sampler_closed_loop
COMMON=(--task LiftBarrier --method wo_cls --checkpoint "$RUN" --episodes 20 --workers 2 --camera-height 128 --camera-width 128)
mkdir -p "$OUT"
[ -f "$OUT/ddim10.json" ] || $CLSDP eval "${COMMON[@]}" --sampler ddim --num-inference-steps 10 --out "$OUT/ddim10.json" 2>&1 | tail -1
[ -f "$OUT/ddpm100.json" ] || $CLSDP eval "${COMMON[@]}" --sampler ddpm --num-inference-steps 100 --out "$OUT/ddpm100.json" 2>&1 | tail -1
