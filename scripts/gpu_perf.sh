#!/usr/bin/env bash
# The bench rows of docs/performance.md's GPU section in one 10-minute call (MuJoCo's wheels in .whl/):
#   bash scripts/gpu_perf.sh
# batch scaling of the bare step and the closed loop with memory (8k-131k), then the forward and reverse
# gradient engines at the tuning batches (256, 1,024, 4,096).  Writes $OUT/bench-scale.json,
# $OUT/bench-grad.json and their logs.
set -uo pipefail
source scripts/gpu_env.sh
timeout ${SCALE_LIMIT:-260} python3 -m hicjax.bench --batch 8192 32768 65536 131072 --kind bare closed \
  --json "$OUT/bench-scale.json" 2>&1 | grep -v "^Module" | tail -30 | tee "$OUT/bench-scale.log"
timeout ${GRAD_LIMIT:-240} python3 -m hicjax.bench --batch 256 1024 4096 --kind grad_fwd grad_rev \
  --grad-batch 256 1024 4096 --json "$OUT/bench-grad.json" 2>&1 | grep -v "^Module" | tail -30 | tee "$OUT/bench-grad.log"
