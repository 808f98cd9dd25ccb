# Tune the intention thresholds and the exponent of b(s) by forward-mode gradients over batches of
# randomized 4 s rollouts: force regulation, doctor safety, guiding effort and null-space disturbance.
base: configs/default.yaml
overrides:
  scenario.duration: 4.0
params:
  factors.f_0: {bounds: [6.0, 30.0]}      # [N]
  factors.tau_0: {bounds: [0.5, 10.0]}    # [N m]
  factors.r_h: {bounds: [0.04, 0.30]}     # [m]
  factors.r_b: {bounds: [0.04, 0.30]}     # [m]
  factors.p: {bounds: [2.0, 12.0], scale: linear}
weights:
  force_err: 1.0
  peak_force: 0.2
  link_force: 0.1
  guiding_effort: 0.2
  null_disturbance: 1.0e+5
engine: forward
steps: 20
batch: 4
lr: 0.1
clip: 1.0
checkpoint_every: 5
seed: 0
eval: {rollouts: 16, seed: 1000, search: true}
