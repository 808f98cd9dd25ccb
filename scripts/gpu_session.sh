#!/usr/bin/env bash
# The GPU work still to do, in the order that matters (one 10-minute call each line; carry .whl and the
# runs/gpu-*.tgz the earlier calls of the same script returned):
#   BEFORE=before.tar.gz bash scripts/gpu_safety_study.sh contact  # after a change of the tissue (a sourced
#                                                          #   scenario.neck_damping): paired with the code before it
#                                                          #   (done at 4ae07f6: docs/runs/2026-12-25-h100-contact/)
#   bash scripts/gpu_faults.sh                             # sweeps/faults.yaml ×10,240 per variant (resumes)
#   bash scripts/gpu_contest.sh                            # tune_gpu at 3 replicates, tune_quality, tune_comfort
#   bash scripts/gpu_perf.sh                               # the bench, the sweep kind included
#   bash scripts/gpu_warp.sh                               # MuJoCo Warp against the JAX physics (its wheel in parts)
#   bash scripts/gpu_speed.sh e2e | graphs | folded        # a sweep's end-to-end speed, command buffers, the fold
# and the older parts of this script:
#   bash scripts/gpu_session.sh safety   # the default mix ×10,240, then every study variant ×1,024
#   bash scripts/gpu_session.sh tune     # sweeps/tune.yaml end to end (scripts/gpu_tune.sh tune)
#   bash scripts/gpu_session.sh rest     # gradient quality, then the bench at the tuning and sweep batches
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
