#!/usr/bin/env bash
# The safety study on one GPU, in parts that each fit one 10-minute call:
#   bash scripts/gpu_safety_study.sh acceptance [SEED]   # the acceptance: the 12 s default mix at 10,240 rollouts,
#     the default controller paired with "previous" (the one before the landing changes) on the same scenarios of
#     seed SEED (default 20261226, used by no earlier measurement), then sweeps/landing.yaml (each change alone) at
#     2,048 per variant (LANDING=0 leaves it out)
#   bash scripts/gpu_safety_study.sh contact [SEED]      # the neck's tissue as the probe–neck contact (the scene
#     since 2026-12-25) against the MuJoCo contact before it, paired: sweeps/contact.yaml (the default mix and
#     fibrotic necks, CONTACT_ROLLOUTS per variant, default 10,240) of seed SEED (default 20270101, used by no
#     earlier measurement) with this tree's code, then with the code of BEFORE (a tarball of the tree before the
#     change, made by `git archive -o before.tar.gz COMMIT`, carried beside the tree) on the same scenarios
#   bash scripts/gpu_safety_study.sh lead [SEED]         # a_f's force-rate lead: sweeps/lead.yaml (the default mix and
#     fibrotic necks, with and without the lead, LEAD_ROLLOUTS per variant, default 10,240) of seed SEED (default
#     20270102, used by no earlier measurement), then the study (as `study` below) unless STUDY=0
#   bash scripts/gpu_safety_study.sh gate [SEED]         # recovery's descent gate: sweeps/gate.yaml (as lead, with and
#     without modes.descent_gate; GATE_ROLLOUTS per variant, default 10,240) of seed SEED (default 20270103, used by no
#     earlier measurement), then the study unless STUDY=0
#   bash scripts/gpu_safety_study.sh damping [SEED]      # the main task's damping: sweeps/damping.yaml (the paper's
#     d = 2√k against ζ-damping on the task inertia, on the default mix and on fibrotic necks; DAMPING_ROLLOUTS per
#     variant, default 10,240) of seed SEED (default 20270105, used by no earlier measurement), then the study
#     unless STUDY=0
#   bash scripts/gpu_safety_study.sh default [SEED]      # the default controller alone at 10,240 rollouts
#   bash scripts/gpu_safety_study.sh yield [SEED]        # sweeps/yield.yaml (the stiffness filter's fall at 30 ms
#     against 5 ms, on the default mix and on fibrotic necks) at 10,240 rollouts per variant (YIELD_ROLLOUTS=N for
#     another size) of seed SEED (default 20261231, used by no earlier measurement); YIELD_SPEC=FILE for another spec
#   bash scripts/gpu_safety_study.sh study               # every variant of sweeps/study.yaml at 1,024 rollouts
#     (STUDY_SPEC=FILE for another spec, e.g. one whose tuned variant scripts/tuned_variant.py wrote; STUDY_ROLLOUTS=N
#     for another size)
# Each rollout is 12 s, on common random numbers.  Expects MuJoCo's wheels in .whl/ on a machine with JAX+CUDA
# but without MuJoCo, and writes each sweep's tables (rollouts.csv with the scenario of every rollout, points.csv,
# paired.csv, summary.json, the spec and the log) as $OUT/NAME.tgz (default OUT: runs/gpu).
set -euo pipefail
part=${1:?usage: gpu_safety_study.sh acceptance [SEED] | contact [SEED] | lead [SEED] | gate [SEED] | damping [SEED] | default [SEED] | yield [SEED] | study}
seed=${2:-$(case "$part" in contact) echo 20270101 ;; lead) echo 20270102 ;; gate) echo 20270103 ;; damping) echo 20270105 ;; yield) echo 20261231 ;; *) echo 20261226 ;; esac)}
source scripts/gpu_env.sh
work=$(mktemp -d)
sweep() {  # NAME SPEC ARGS...: one sweep into $work/NAME, its log beside its tables, packed into $OUT/NAME.tgz
  local name=$1 spec=$2
  shift 2
  python3 -m hicjax.cli sweep "$spec" --out "$work/$name" --json "$@" > "$work/$name.json" 2> "$work/$name.log"
  mv "$work/$name.json" "$work/$name/summary-cli.json"
  mv "$work/$name.log" "$work/$name/sweep.log"
  rm -rf "$work/$name/chunks"
  tar -czf "$OUT/$name.tgz" -C "$work" "$name"
  grep -v Warning "$work/$name/sweep.log" | tail -3
}
case "$part" in
  acceptance)
    printf 'base: configs/default.yaml\nvariants:\n  default: {}\n  previous: {modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0}\nseed: %s\n' \
      "$seed" > "$work/acceptance.yaml"
    sweep acceptance "$work/acceptance.yaml" --rollouts 10240
    if [ "${LANDING:-1}" != 0 ]; then sweep landing sweeps/landing.yaml; fi ;;
  contact)
    sed "s/^seed: .*/seed: $seed/" sweeps/contact.yaml > "$work/contact.yaml"
    sweep contact "$work/contact.yaml" --rollouts "${CONTACT_ROLLOUTS:-10240}"
    mkdir -p "$work/before" && tar -xzf "${BEFORE:?BEFORE=before.tar.gz: the tree before the change}" -C "$work/before"
    (cd "$work/before" && sweep contact_before "$work/contact.yaml" --rollouts "${CONTACT_ROLLOUTS:-10240}") ;;
  lead)
    sed "s/^seed: .*/seed: $seed/" sweeps/lead.yaml > "$work/lead.yaml"
    sweep lead "$work/lead.yaml" --rollouts "${LEAD_ROLLOUTS:-10240}"
    if [ "${STUDY:-1}" != 0 ]; then sweep study "${STUDY_SPEC:-sweeps/study.yaml}" --rollouts "${STUDY_ROLLOUTS:-1024}"; fi ;;
  gate)
    sed "s/^seed: .*/seed: $seed/" sweeps/gate.yaml > "$work/gate.yaml"
    sweep gate "$work/gate.yaml" --rollouts "${GATE_ROLLOUTS:-10240}"
    if [ "${STUDY:-1}" != 0 ]; then sweep study "${STUDY_SPEC:-sweeps/study.yaml}" --rollouts "${STUDY_ROLLOUTS:-1024}"; fi ;;
  damping)
    sed "s/^seed: .*/seed: $seed/" sweeps/damping.yaml > "$work/damping.yaml"
    sweep damping "$work/damping.yaml" --rollouts "${DAMPING_ROLLOUTS:-10240}"
    if [ "${STUDY:-1}" != 0 ]; then sweep study "${STUDY_SPEC:-sweeps/study.yaml}" --rollouts "${STUDY_ROLLOUTS:-1024}"; fi ;;
  default)
    printf 'base: configs/default.yaml\nvariants: {default: {}}\nseed: %s\n' "$seed" > "$work/default.yaml"
    sweep default "$work/default.yaml" --rollouts 10240 ;;
  yield)
    sed "s/^seed: .*/seed: $seed/" "${YIELD_SPEC:-sweeps/yield.yaml}" > "$work/yield.yaml"
    sweep yield "$work/yield.yaml" --rollouts "${YIELD_ROLLOUTS:-10240}" ;;
  study)
    sweep study "${STUDY_SPEC:-sweeps/study.yaml}" --rollouts "${STUDY_ROLLOUTS:-1024}" ;;
  *) echo "unknown part $part" >&2; exit 2 ;;
esac
