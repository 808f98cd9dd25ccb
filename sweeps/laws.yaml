# The controller's structural choices: the stiffness law (ours vs the paper's printed one), smooth vs hard
# switching, the decoupling compensation tau_d and the cancellation of the measured external torque:
# 2 × 2 × 2 × 2 = 16 points, 8 randomized rollouts of 6 s each, on common random numbers.
base: configs/default.yaml
axes:
  modes.stiffness_law: [default, paper]
  modes.switching: [smooth, hard]
  controller.tau_d: [true, false]
  controller.cancel_external: [false, true]
combine: grid
rollouts: 8
seed: 3
objective: {metric: scan_force_rms_err, goal: min}
chunk: 64
