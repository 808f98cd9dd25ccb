#!/usr/bin/env bash
# The study on one GPU (as run for README's Results), in two parts that each fit one 10-minute call:
#   bash scripts/gpu_safety_study.sh default [SEED]   # the default mix at 10,240 rollouts (the safety acceptance
#     run) on scenario seed SEED (default 20261221, used by no earlier measurement; seed 11 is the study's own)
#   bash scripts/gpu_safety_study.sh study     # every variant of sweeps/study.yaml at 1,024 rollouts
#     (STUDY_SPEC=FILE for another spec, e.g. one whose tuned variant scripts/tuned_variant.py wrote, or
#     sweeps/touchdown.yaml; STUDY_ROLLOUTS=N for another size)
# Each rollout is 12 s, on common random numbers.  Expects MuJoCo's wheels in .whl/ on a machine with JAX+CUDA
# but without MuJoCo, and writes the tables as $OUT/PART.tgz (default OUT: runs/gpu).
set -euo pipefail
part=${1:?usage: gpu_safety_study.sh default [SEED] | study}
seed=${2:-20261221}
source scripts/gpu_env.sh
work=$(mktemp -d)
if [ "$part" = default ]; then
  printf 'base: configs/default.yaml\nvariants: {default: {}}\nseed: %s\n' "$seed" > "$work/default.yaml"
  python3 -m hicjax.cli sweep "$work/default.yaml" --rollouts 10240 --chunk 5120 --out "$work/default" --json > "$work/summary.json"
else
  python3 -m hicjax.cli sweep "${STUDY_SPEC:-sweeps/study.yaml}" --rollouts "${STUDY_ROLLOUTS:-1024}" --out "$work/study" --json > "$work/summary.json"
fi
mv "$work/summary.json" "$work/$part/"
rm -rf "$work/$part/chunks"
tar -czf "$OUT/$part.tgz" -C "$work" "$part"  # spec, points, paired, rollouts, summary, figure
