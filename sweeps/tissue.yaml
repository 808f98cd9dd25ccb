# The neck's tissue across its axis (scenario.neck_tissue, docs/design.md §7), on scenarios that all have a head
# turn (the interaction that carries the neck sideways into the probe's flank), paired on common random numbers
# (rollout r of both variants is the same scenario): the lateral tissue (the default scene) against the axial one
# (the scene before, its flank rigid).  On the CPU: hicjax sweep sweeps/tissue.yaml --rollouts 192.  The GPU's
# measurement is another one, the default mix (a turn in a fifth of its rollouts) at 10,240 rollouts of seed
# 20261229: bash scripts/gpu_safety_study.sh tissue.
base: configs/default.yaml
overrides: {scenario.turn.prob: 1.0}
variants:
  lateral: {}
  axial: {scenario.neck_tissue: axial}
rollouts: 2048
seed: 20261230
objective: {metric: time_neck_over_limit, goal: min}
