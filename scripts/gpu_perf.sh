#!/usr/bin/env bash
# The bench rows of docs/performance.md's GPU section in one 10-minute call (MuJoCo's wheels in .whl/):
#   bash scripts/gpu_perf.sh
# 1. what a sweep runs against the lighter rows, over a horizon that reaches the neck (3 s: the start-up recovery
#    lands at ≈ 1.7 s): the bare step, the closed loop returning one field, and the sweep's program (every record
#    field, fold and book kept) at 8,192 and 32,768 (bench-sweep.json);
# 2. batch scaling of the bare step and the closed loop with memory at 200 steps (8k-131k, bench-scale.json);
# 3. the forward and reverse gradient engines at the tuning batches (256, 1,024, 4,096; bench-grad.json).
set -uo pipefail
source scripts/gpu_env.sh
timeout ${SWEEP_LIMIT:-240} python3 -m hicjax.bench --batch 8192 32768 --kind bare closed sweep --steps 3000 --repeat 1 \
  --json "$OUT/bench-sweep.json" 2>&1 | grep -v "^Module" | tail -30 | tee "$OUT/bench-sweep.log"
timeout ${SCALE_LIMIT:-200} python3 -m hicjax.bench --batch 8192 32768 65536 131072 --kind bare closed \
  --json "$OUT/bench-scale.json" 2>&1 | grep -v "^Module" | tail -30 | tee "$OUT/bench-scale.log"
timeout ${GRAD_LIMIT:-140} python3 -m hicjax.bench --batch 256 1024 4096 --kind grad_fwd grad_rev \
  --grad-batch 256 1024 4096 --json "$OUT/bench-grad.json" 2>&1 | grep -v "^Module" | tail -30 | tee "$OUT/bench-grad.log"
