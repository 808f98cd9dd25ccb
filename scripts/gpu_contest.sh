#!/usr/bin/env bash
# The tuning contest on one GPU, resumable across calls and sessions: sweeps/tune_gpu.yaml at replicates 0, 1, 2
# (other training and validation streams, the same held-out scenarios), then sweeps/tune_quality.yaml and
# sweeps/tune_comfort.yaml at replicate 0.  Each call advances the first unfinished one (its tarball
# runs/gpu-NAME.tgz carried back in, as scripts/gpu_tune.sh resumes it) within CALL_S seconds, and writes
#   $OUT/NAME.tgz (the tuning directory), $OUT/NAME.log, $OUT/jax-cache.tgz, $OUT/contest.txt (what is done).
# Carry .whl and every runs/gpu-*.tgz from earlier calls.  Afterwards, on any machine:
#   hicjax report runs/tune_gpu runs/tune_gpu-r1 runs/tune_gpu-r2   # the replicates' table, orders they agree on
#   python scripts/tuned_variant.py sweeps/tune_gpu.yaml runs/tune_gpu   # the pick on validation, the held-out rule
set -uo pipefail
export OUT=${OUT:-runs/gpu}
mkdir -p "$OUT"
for job in tune_gpu:0 tune_gpu:1 tune_gpu:2 tune_quality:0 tune_comfort:0; do
  spec=${job%:*} rep=${job#*:}
  name=$spec$([ "$rep" != 0 ] && echo "-r$rep")
  if [ -f "runs/gpu-$name.tgz" ] && tar -tzf "runs/gpu-$name.tgz" | grep -q 'evaluation.json'; then
    echo "$name: done" | tee -a "$OUT/contest.txt"; cp "runs/gpu-$name.tgz" "$OUT/$name.tgz"; continue
  fi
  TUNE_SPEC=sweeps/$spec.yaml TUNE_REPLICATE=$rep TUNE_LIMIT=$(( ${CALL_S:-580} - SECONDS - 40 )) \
    bash scripts/gpu_tune.sh tune
  echo "$name: $(tar -tzf "$OUT/$name.tgz" | grep -q evaluation.json && echo done || echo 'to resume')" \
    | tee -a "$OUT/contest.txt"
  break
done
