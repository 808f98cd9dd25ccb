#!/usr/bin/env bash
# The tuning contest on one GPU (hicjax contest; docs/results.md, "The tuning contest"); carry .whl
# (scripts/gpu_wheels.sh) and, to resume, runs/gpu-contest.tgz and runs/gpu-jax-cache.tgz from the last call:
#   bash scripts/gpu_contest.sh gates     # every problem's gate at its spec's size (64 draws × 256 scenarios), the
#                                         #   null control (sweeps/tune.yaml, from the defaults) last; one call
#   bash scripts/gpu_contest.sh contest   # the problems' contests in turn, resumed where the last call stopped
#                                         #   (every round is checkpointed); as many calls as it takes
# PROBLEMS="sweeps/a.yaml ..." replaces the problem list, NULL_CONTROL= leaves the null control out of the gates.
# Writes $OUT/contest.tgz (the contest directory: per problem gate.*, state.json, contest.*, curves.png;
# contests.md), $OUT/contest.log, $OUT/jax-cache.tgz and $OUT/gpu.txt.  Then, on any machine:
#   mkdir -p docs/runs/DATE-CARD && tar -xzf contest.tgz -C docs/runs/DATE-CARD
set -uo pipefail
part=${1:?usage: gpu_contest.sh gates|contest}
source scripts/gpu_env.sh
w=$(mktemp -d)
[ -f runs/gpu-contest.tgz ] && tar -xzf runs/gpu-contest.tgz -C "$w"
[ -f runs/gpu-jax-cache.tgz ] && mkdir -p "$JAX_COMPILATION_CACHE_DIR" && tar -xzf runs/gpu-jax-cache.tgz -C "$JAX_COMPILATION_CACHE_DIR"
problems=${PROBLEMS:-"sweeps/tune_quiet.yaml sweeps/tune_mistuned.yaml sweeps/tune_stiff_neck.yaml sweeps/tune_press15.yaml"}
case "$part" in
  gates) args="$problems ${NULL_CONTROL-sweeps/tune.yaml} --gate-only" ;;
  contest) args="$problems" ;;
esac
timeout $(( ${CALL_S:-585} - SECONDS - 25 )) python3 -m hicjax.cli contest $args --out "$w/contest" 2>&1 \
  | grep -v "^Module\|Warning" | tee "$OUT/contest.log"
tar -czf "$OUT/contest.tgz" -C "$w" contest
tar -czf "$OUT/jax-cache.tgz" -C "$JAX_COMPILATION_CACHE_DIR" .
ls -l "$OUT"
