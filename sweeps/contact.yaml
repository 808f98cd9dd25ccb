# The probe–neck contact: the default mix and fibrotic necks (docs/design.md §7, "The neck's tissue is the
# contact"), to be paired with the same spec run by the code before the change (scripts/gpu_safety_study.sh
# contact) on the same scenarios.  On the CPU: hicjax sweep sweeps/contact.yaml --rollouts 32 (2 × 32 rollouts of
# 12 s, about 10 min).
base: configs/default.yaml
variants:
  default: {}
  stiff_neck: {scenario.neck_population: stiff_neck}
seed: 20270101
objective: {metric: time_neck_over_limit, goal: min}
