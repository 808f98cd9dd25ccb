# The main task's damping: the paper's d = 2√k (the default, a damping ratio of 1/√Λ, about 0.5 for the arm's 4 kg
# along the probe axis) against ζ-damping on the task inertia (controller.damping: lambda, ζ = 1), on the default mix
# and on fibrotic necks, paired.  On the CPU: hicjax sweep sweeps/damping.yaml --rollouts 96 (4 × 96 rollouts of
# 12 s, about 15 min on two cores).
base: configs/default.yaml
variants:
  default: {}
  damping_lambda: {controller.damping: lambda}
  stiff_neck: {scenario.neck_population: stiff_neck}
  stiff_neck_damping_lambda: {scenario.neck_population: stiff_neck, controller.damping: lambda}
seed: 20270104
objective: {metric: time_neck_over_limit, goal: min}
