# The recovery's landing and the touchdown, on scenarios that all have a head turn (the interaction whose
# recovery lands on the neck), paired on common random numbers (rollout r of every variant is the same
# scenario): the default controller, the one before the landing changes ("previous"), each change alone on top
# of "previous", and the descent's clearance and speed.  On one GPU with the acceptance:
#   bash scripts/gpu_safety_study.sh acceptance SEED
base: configs/default.yaml
overrides: {scenario.turn.prob: 1.0}
variants:
  default: {}
  previous: {modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0}
  approach_only: {modes.replan_error: 0.0, controller.damping_rate: 0.0}   # the bounded-speed descent alone
  replan_only: {modes.approach_speed: 0.0, controller.damping_rate: 0.0}   # the restart from the probe's pose alone
  damping_rate_only: {modes.approach_speed: 0.0, modes.replan_error: 0.0}  # the rate-bounded damping alone
  clearance_15mm: {modes.approach_clearance: 0.015}
  speed_3cm: {modes.approach_speed: 0.03}
  recovery_8cm: {modes.recovery_speed: 0.08}      # the first stretch slower
  fixed_duration: {modes.recovery_speed: 0.001}   # the first stretch over T_rec always, as before
rollouts: 2048
seed: 20261227
objective: {metric: time_neck_over_limit, goal: min}
