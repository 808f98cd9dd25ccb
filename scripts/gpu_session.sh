#!/usr/bin/env bash
# What one GPU lease measures, in the order that matters, each part tee'd to $OUT as it finishes:
#   bash scripts/gpu_session.sh safety   # the default mix ×10,240, then every study variant ×1,024
#   bash scripts/gpu_session.sh tune     # sweeps/tune.yaml end to end (scripts/gpu_tune.sh tune)
#   bash scripts/gpu_session.sh rest     # gradient quality, then the bench at the tuning and sweep batches
#   bash scripts/gpu_warp.sh             # MuJoCo Warp against the JAX physics (its wheel comes in three parts)
set -uo pipefail
part=${1:?usage: gpu_session.sh safety|tune|rest}
export OUT=${OUT:-runs/gpu}
mkdir -p "$OUT"
case "$part" in
  safety)
    (time bash scripts/gpu_safety_study.sh default) 2>&1 | tee "$OUT/log-default.txt"
    (time bash scripts/gpu_safety_study.sh study) 2>&1 | tee "$OUT/log-study.txt" ;;
  tune)
    (time bash scripts/gpu_tune.sh tune) 2>&1 | tail -80 > "$OUT/log-tune.txt" ;;
  rest)
    (time bash scripts/gpu_tune.sh gradcheck) 2>&1 | tail -60 > "$OUT/log-gradcheck.txt"
    source scripts/gpu_env.sh
    (time python3 -m hicjax.bench --batch 256 1024 4096 32768 65536 --kind bare closed grad_fwd grad_rev \
       --grad-batch 256 1024 4096 --json "$OUT/bench.json") 2>&1 | tail -40 > "$OUT/log-bench.txt" ;;
esac
