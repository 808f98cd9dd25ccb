#!/usr/bin/env bash
# A/B of the closed-loop cycle on one GPU: the hicjax/ package copied into .ab/old/ (an earlier commit's,
# carried as an ignored path) against the working tree's, in alternating processes on the same card.
#   mkdir -p .ab/old && git archive COMMIT hicjax | tar -x -C .ab/old   # then carry .ab with the run
#   bash scripts/gpu_cycle_ab.sh                                       # AB_BATCH, AB_ROUNDS to change
set -uo pipefail
source scripts/gpu_env.sh
here=$PWD
for r in $(seq "${AB_ROUNDS:-2}"); do
  for v in old new; do
    dir=$here; [ "$v" = old ] && dir=$here/.ab/old
    (cd "$dir" && python3 -m hicjax.bench --batch "${AB_BATCH:-32768}" --kind controller closed --repeat 3) 2>&1 \
      | grep " batch " | sed "s/^/$v /" | tee -a "$OUT/cycle_ab.txt"
  done
done
