#!/usr/bin/env bash
# The tuning's last GPU call: resume sweeps/tune.yaml (runs/gpu-tune.tgz, runs/gpu-jax-cache.tgz carried) and,
# once its held-out evaluation is written, the study with the tuned variant set to the candidate that
# scripts/tuned_variant.py picks (on the validation batch), in the time the call has left.
#   CALL_S=590 TUNE_LIMIT=400 bash scripts/gpu_tune_finish.sh
set -uo pipefail
export OUT=${OUT:-runs/gpu}
mkdir -p "$OUT"
(time bash scripts/gpu_tune.sh tune) 2>&1 | tail -80 > "$OUT/log-tune.txt"
source scripts/gpu_env.sh
t=$(mktemp -d) && tar -xzf "$OUT/tune.tgz" -C "$t"
if [ -f "$t/evaluation.json" ]; then
  python3 scripts/tuned_variant.py sweeps/tune.yaml "$t" --study sweeps/study.yaml --out "$t/study-tuned.yaml" \
    | tee "$OUT/tuned.txt"
  left=$(( ${CALL_S:-590} - SECONDS - 15 ))
  echo "study with the tuned candidate, $left s left" | tee -a "$OUT/tuned.txt"
  (time STUDY_SPEC="$t/study-tuned.yaml" timeout "$left" bash scripts/gpu_safety_study.sh study) 2>&1 \
    | tail -30 > "$OUT/log-study.txt"
fi
