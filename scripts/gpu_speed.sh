#!/usr/bin/env bash
# A sweep's speed on one GPU (docs/performance.md), one 10-minute call each (carry .whl: scripts/gpu_wheels.sh):
#   bash scripts/gpu_speed.sh e2e     # sweeps/speed.yaml (3 variants × 10,240 rollouts of 12 s, chunk from
#                                     #   memory) from an empty compilation cache, then again warm; then the bench's
#                                     #   closed, sweep (folded record) and record (windowed) kinds at that batch
#   bash scripts/gpu_speed.sh graphs  # XLA's command buffers with WHILE and CONDITIONAL against the default flags:
#                                     #   $KINDS (default closed) at $BATCHES (default 1,024), $STEPS steps (1,000);
#                                     #   the gradient rows at the same batches (each program compiles in 60-100 s)
#   bash scripts/gpu_speed.sh folded  # the bench's sweep kind (folded record) against record (windowed), 30,720
#   BEFORE=before.tar.gz bash scripts/gpu_speed.sh before  # the bench's closed and sweep kinds at 32,768 in this
#                                     #   tree and in BEFORE's (a tarball of an earlier tree: git archive), one machine
# E2E_S (200) and BENCH_S (220) limit each sweep and the bench, E2E_KINDS (closed sweep record) the bench's kinds.
# Writes to $OUT: e2e-{cold,warm}.{json,log,wall}, e2e-bench.json; graphs-{cmdbuf,default}.json and .log;
# folded-bench.json; before-{now,then}.json.
set -uo pipefail
source scripts/gpu_env.sh
part=${1:?usage: gpu_speed.sh e2e|graphs|folded|before}
w=$(mktemp -d)
case "$part" in
  e2e)
    export JAX_COMPILATION_CACHE_DIR="$w/cache"
    for run in cold warm; do
      t0=$(date +%s.%N)
      timeout ${E2E_S:-200} python3 -m hicjax.cli sweep sweeps/speed.yaml --out "$w/$run" --json > "$OUT/e2e-$run.json" \
        2> "$OUT/e2e-$run.log"
      python3 -c "print(round($(date +%s.%N) - $t0, 1))" > "$OUT/e2e-$run.wall"
      echo "$run: $(cat "$OUT/e2e-$run.wall") s wall"; grep -v "^Module\|Warning" "$OUT/e2e-$run.log" | tail -4
    done
    timeout ${BENCH_S:-220} python3 -m hicjax.bench --batch 30720 --steps 3000 --repeat 1 --kind ${E2E_KINDS:-closed sweep record} \
      --json "$OUT/e2e-bench.json" 2>&1 | grep -v "^Module" | tail -5 ;;
  graphs)
    # command buffers first (the new flags), then the default, each in its own process (XLA reads its flags once)
    buffers="--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,WHILE,CONDITIONAL"
    for name in cmdbuf default; do
      flags=""; [ "$name" = cmdbuf ] && flags="$buffers"
      XLA_FLAGS="$flags" timeout ${GRAPH_S:-270} python3 -m hicjax.bench --batch ${BATCHES:-1024} \
        --grad-batch ${BATCHES:-1024} --steps ${STEPS:-1000} --repeat 1 --kind ${KINDS:-closed} \
        --json "$OUT/graphs-$name.json" > "$OUT/graphs-$name.log" 2>&1
      echo "$name (XLA_FLAGS=$flags):"; grep -v "^Module" "$OUT/graphs-$name.log" | tail -4
    done ;;
  folded)
    # the sweep's folded record against the windowed one (before/after in one process)
    timeout 230 python3 -m hicjax.bench --batch 30720 --steps 1000 --repeat 1 --kind sweep record \
      --json "$OUT/folded-bench.json" 2>&1 | grep -v "^Module" | tail -4 ;;
  before)
    mkdir -p "$w/before" && tar -xzf "${BEFORE:?BEFORE=FILE.tar.gz: the earlier tree}" -C "$w/before"
    b="--batch 32768 --steps 2000 --repeat 1 --kind closed sweep"
    timeout 280 python3 -m hicjax.bench $b --json "$OUT/before-now.json" 2>&1 | grep -v "^Module" | tail -4
    out=$(realpath "$OUT")
    (cd "$w/before" && timeout 280 python3 -m hicjax.bench $b --json "$out/before-then.json" 2>&1 | grep -v "^Module" \
      | tail -4) ;;
esac
