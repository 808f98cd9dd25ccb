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
  clearance_10mm: {modes.approach_clearance: 0.010}
  clearance_20mm: {modes.approach_clearance: 0.020}
  speed_2cm: {modes.approach_speed: 0.02}
  speed_8cm: {modes.approach_speed: 0.08}
rollouts: 2048
seed: 20261224
objective: {metric: time_neck_over_limit, goal: min}
