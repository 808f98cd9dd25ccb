# Why the stepping baselines fail on the current controller (docs/results.md, the study; docs/design.md, the
# rate-bounded damping): hard switching (factors thresholded, stiffness switched in one cycle) and the prior work's
# per-mode impedances, each with and without the rate-bounded damping; hard switching also with the controller
# before the landing changes.  The study's scenarios (seed 11), paired.
# On the CPU: hicjax sweep sweeps/hard_switching.yaml (5 variants × 32 rollouts, 7 min).
base: configs/default.yaml
variants:
  hard_switching: {modes.switching: hard, modes.handover_time: 0.0, controller.stiffness_filter: 0.0}
  hard_no_damping_rate: {modes.switching: hard, modes.handover_time: 0.0, controller.stiffness_filter: 0.0,
                         controller.damping_rate: 0.0}
  hard_previous: {modes.switching: hard, modes.handover_time: 0.0, controller.stiffness_filter: 0.0,
                  modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0}
  prior_work: {modes.stiffness_law: per_mode, modes.handover_time: 0.0, controller.stiffness_filter: 0.0}
  prior_work_no_damping_rate: {modes.stiffness_law: per_mode, modes.handover_time: 0.0,
                               controller.stiffness_filter: 0.0, controller.damping_rate: 0.0}
rollouts: 32
seed: 11
objective: {metric: would_stop, goal: min}
