#!/usr/bin/env bash
# Tuning measurements on one GPU, each part one 10-minute call:
#   bash scripts/gpu_tune.sh gradcheck   # pathwise vs finite-difference gradients at batches 16 … 4,096
#     (GC_BATCHES=1024 GC_REPEATS=3 for one size per call; GC_PER_CALL rollouts per compiled FD call)
#   bash scripts/gpu_tune.sh diagnose    # where the bias comes from: per interaction type and term, pathwise vs FD
#     at h and h/4 and the tangent's growth, 1,024 scenarios each, for sweeps/tune.yaml and sweeps/tune_gpu.yaml
#     (the remedies); then gradcheck of tune_gpu.yaml at 1,024 × 3 (DIAG_BATCH sets the size)
#   bash scripts/gpu_tune.sh tune        # sweeps/tune.yaml: gradient, random, grid, CMA-ES; held-out on 1,024
#     (TUNE_SPEC=sweeps/tune_gpu.yaml for the gradient's remedies; tune_quality.yaml, tune_comfort.yaml for
#     the ends of the trade-off front; each its own tuning directory and tarball, TUNE_NAME; TUNE_REPLICATE=K for
#     replicate K of the contest, its tarball NAME-rK)
# The tuning directory goes back as $OUT/NAME.tgz (NAME: the spec's file name, e.g. tune); a later call given
# it as runs/gpu-NAME.tgz resumes it
# (every phase checkpoints); given $OUT/jax-cache.tgz as runs/gpu-jax-cache.tgz too, it skips the compiles
# on the same card.  A call on the machine still warm from the last one resumes from what that left in /tmp.
# Expects MuJoCo's wheels (and cmaes) in .whl/ on a machine with JAX+CUDA.
set -euo pipefail
part=${1:?usage: gpu_tune.sh gradcheck|diagnose|tune}
source scripts/gpu_env.sh
if [ "$part" = diagnose ]; then
  for spec in tune tune_gpu; do
    timeout "${DIAG_LIMIT:-200}" python3 -m hicjax.cli gradcheck "sweeps/$spec.yaml" --diagnose --batches "${DIAG_BATCH:-1024}" \
      --out "$OUT/diagnose-$spec" 2>&1 | tail -30 | tee "$OUT/diagnose-$spec.log"
  done
  timeout "${DIAG_LIMIT:-200}" python3 -m hicjax.cli gradcheck sweeps/tune_gpu.yaml --batches "${DIAG_BATCH:-1024}" \
    --repeats 3 --per-call 12288 --out "$OUT/gradcheck-tune_gpu" 2>&1 | tail -30 | tee "$OUT/gradcheck-tune_gpu.log"
elif [ "$part" = gradcheck ]; then
  python3 -m hicjax.cli gradcheck sweeps/tune.yaml --batches "${GC_BATCHES:-16,256,1024,4096}" \
    --repeats "${GC_REPEATS:-3}" --per-call "${GC_PER_CALL:-12288}" \
    --params "controller.K1g[2],controller.K2g,factors.f_0,factors.p_scale[2],factors.r_h,thresholds.a_ft" \
    --out "$OUT/gradcheck-${GC_BATCHES:-all}" 2>&1 | tee "$OUT/gradcheck.log"  # its CSV grows as it measures
else
  # on a machine still warm from the last call, its tuning directory and compiled programs are still there
  spec=${TUNE_SPEC:-sweeps/tune.yaml}
  rep=${TUNE_REPLICATE:-0}
  name=${TUNE_NAME:-$(basename "$spec" .yaml)$([ "$rep" != 0 ] && echo "-r$rep")}
  work=${TUNE_WORK:-/tmp/hicjax-tune-work/$name}
  mkdir -p "$work/tune"
  if [ ! -f "$work/tune/checkpoint.json" ] && [ -f "runs/gpu-$name.tgz" ]; then tar -xzf "runs/gpu-$name.tgz" -C "$work/tune"; fi
  if [ -z "$(ls -A "$JAX_COMPILATION_CACHE_DIR" 2>/dev/null)" ] && [ -f runs/gpu-jax-cache.tgz ]; then
    mkdir -p "$JAX_COMPILATION_CACHE_DIR" && tar -xzf runs/gpu-jax-cache.tgz -C "$JAX_COMPILATION_CACHE_DIR"
  fi
  # stopped inside the call's limit so that the checkpointed directory still goes back (rerun to resume)
  timeout -s INT "${TUNE_LIMIT:-540}" python3 -m hicjax.cli tune "$spec" --replicate "$rep" --out "$work/tune" 2>&1 \
    | tee "$OUT/$name.log" || true
  tar -czf "$OUT/$name.tgz" -C "$work/tune" .
  # the compiled programs too, for a resume on a fresh machine of the same card (keys include the device)
  if [ -d "$JAX_COMPILATION_CACHE_DIR" ]; then tar -czf "$OUT/jax-cache.tgz" -C "$JAX_COMPILATION_CACHE_DIR" .; fi
fi
