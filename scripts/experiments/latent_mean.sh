#!/usr/bin/env bash
# Is CLS-DP's gain the prior's representation or the noise of sampling z? The shipped team
# (pretrained/LiftBarrier_clsdp, the comparison's CLS-DP run) deployed with z = the prior's mean on
# the first 20 held-out seeds; compare with the first 20 episodes of
# docs/results/liftbarrier_cpu/LiftBarrier_clsdp.json (sampled z, same seeds). ~2 min.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=docs/learning/latent_mean
mkdir -p "$OUT"
[ -f "$OUT/LiftBarrier_clsdp_mean.json" ] || .venv/bin/clsdp eval --task LiftBarrier --method clsdp \
  --checkpoint pretrained/LiftBarrier_clsdp --episodes 20 --workers 2 --camera-height 128 --camera-width 128 \
  --latent-from mean --out "$OUT/LiftBarrier_clsdp_mean.json" 2>&1 | tail -1
