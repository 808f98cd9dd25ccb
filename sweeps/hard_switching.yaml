# Why hard switching fails on the current controller (docs/results.md, the study): the study's hard_switching
# variant (factors thresholded, stiffness switched in one cycle) with and without the rate-bounded damping, with
# the controller before the landing changes, and on the axial neck tissue; the study's scenarios (seed 11), paired.
# On the CPU: hicjax sweep sweeps/hard_switching.yaml (4 variants × 32 rollouts, 5 min).
base: configs/default.yaml
overrides: {modes.switching: hard, modes.handover_time: 0.0, controller.stiffness_filter: 0.0}
variants:
  hard_switching: {}
  no_damping_rate: {controller.damping_rate: 0.0}
  previous: {modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0}
  axial: {scenario.neck_tissue: axial}
rollouts: 32
seed: 11
objective: {metric: would_stop, goal: min}
