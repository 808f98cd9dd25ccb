# The stiffness filter's fall between 30 ms (`default`: the default until 2026-12-25) and the 5 ms that yields to a sneeze but trips the robot's
# torque-rate limit (sweeps/yield.yaml, docs/results.md 2026-12-25): 20, 15 and 10 ms on the default mix, paired
# on common random numbers; 15 ms is the default since.  On one GPU: YIELD_SPEC=sweeps/yield_fall.yaml YIELD_ROLLOUTS=3072 bash
# scripts/gpu_safety_study.sh yield.
base: configs/default.yaml
variants:
  default: {controller.stiffness_filter: 0.03}
  fall_20ms: {controller.stiffness_filter: 0.02}
  fall_15ms: {controller.stiffness_filter: 0.015}
  fall_10ms: {controller.stiffness_filter: 0.01}
rollouts: 3072
seed: 20261231
objective: {metric: time_neck_over_limit, goal: min}
