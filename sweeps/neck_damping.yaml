# The neck tissue's damping (scenario.neck_damping, docs/design.md §7) on fibrotic and healthy necks, paired.
# On the CPU: hicjax sweep sweeps/neck_damping.yaml --rollouts 32 (5 × 32 rollouts of 12 s, about 7 min).
base: configs/default.yaml
variants:
  stiff_c10: {scenario.neck_population: stiff_neck}
  stiff_c20: {scenario.neck_population: stiff_neck, scenario.neck_damping: 20.0}
  stiff_c40: {scenario.neck_population: stiff_neck, scenario.neck_damping: 40.0}
  healthy_c10: {scenario.neck_population: healthy}
  healthy_c40: {scenario.neck_population: healthy, scenario.neck_damping: 40.0}
seed: 20270101
objective: {metric: time_neck_over_limit, goal: min}
