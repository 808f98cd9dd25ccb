# Tune the main-task stiffness (a common scale on K1g) and the null-space stiffness K2g by forward-mode
# gradients over batches of randomized 4 s rollouts (the default interaction mix).
base: configs/default.yaml
overrides:
  scenario.duration: 4.0
params:
  controller.K1g: {bounds: [0.4, 3.0]}     # scale on [1500 x3 N/m, 100 x3 N m/rad]
  controller.K2g: {bounds: [10.0, 200.0]}  # [N m/rad]
weights:
  force_err: 1.0          # [N^2] while scanning
  peak_force: 0.2         # [N] over the 20 N limit (soft)
  tracking_err: 1000.0    # [m] -> 1 per mm
  progress: 5.0
  null_disturbance: 1.0e+5 # [m^2] -> 0.1 per mm^2
  tau_rate: 1.0
engine: forward
steps: 20
batch: 4
lr: 0.1
clip: 1.0
checkpoint_every: 5
seed: 0
eval: {rollouts: 16, seed: 1000, search: true}
