# Main-task stiffness K1g (translation / rotation), null-space stiffness K2g and the damping rule:
# 4 × 3 × 2 = 24 points, 8 randomized rollouts of 6 s each.
base: configs/default.yaml
axes:
  controller.K1g:
    - [500.0, 500.0, 500.0, 50.0, 50.0, 50.0]
    - [1000.0, 1000.0, 1000.0, 75.0, 75.0, 75.0]
    - [1500.0, 1500.0, 1500.0, 100.0, 100.0, 100.0]
    - [2500.0, 2500.0, 2500.0, 150.0, 150.0, 150.0]
  controller.K2g: {logspace: [20.0, 80.0, 3]}   # [N m/rad]
  controller.damping: [paper, lambda]            # d = 2 sqrt(k), or zeta-damping on the task inertia (static: one compile each)
combine: grid
rollouts: 8
seed: 2
objective: {metric: scan_tracking_err, goal: min}
chunk: 64
