# The recovery's landing and the touchdown, paired on common random numbers (rollout r of every variant is the
# same scenario): the default controller against the one before the landing changes ("previous"), and each
# change alone on top of "previous" (docs/results.md, "Landing on the neck").  On one GPU with the acceptance:
#   bash scripts/gpu_safety_study.sh acceptance SEED
base: configs/default.yaml
variants:
  default: {}
  previous: {modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0}
  approach_only: {modes.replan_error: 0.0, controller.damping_rate: 0.0}   # the bounded-speed descent alone
  replan_only: {modes.approach_speed: 0.0, controller.damping_rate: 0.0}   # the restart from the probe's pose alone
  damping_rate_only: {modes.approach_speed: 0.0, modes.replan_error: 0.0}  # the rate-bounded damping alone
rollouts: 1024
seed: 20261224
objective: {metric: time_neck_over_limit, goal: min}
