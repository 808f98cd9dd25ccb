# The trade-off front's comfort end: sweeps/tune_gpu.yaml (the gradient's remedies, every method at the same
# env-steps) with the humans' comfort terms (guiding effort, link force) weighed 4 and the scan-force error
# 0.25.  TUNE_SPEC=sweeps/tune_comfort.yaml bash scripts/gpu_tune.sh tune.
base: configs/default.yaml
overrides:
  scenario.duration: 8.0
  scenario.scan_T: 5.0
  scenario.scan_length: 0.0375
params:
  controller.K1g[2]: {bounds: [0.4, 2.5]}     # scale on 1500 N/m (z, the probe axis)
  controller.K2g: {bounds: [10.0, 200.0]}     # [N m/rad]
  factors.f_0: {bounds: [6.0, 30.0]}          # [N]
  factors.p_scale[2]: {bounds: [0.4, 2.0]}    # exponent of a_f: 6 x scale
  factors.r_h: {bounds: [0.04, 0.25]}         # [m]
  thresholds.a_ft: {bounds: [0.2, 0.8]}
weights: {force_err: 0.25, over_force: 10.0, would_stop: 10.0, joint_limit: 10.0, rate_margin: 0.1, link_force: 4.0, guiding_effort: 4.0, null_leakage: 1.0, incomplete: 1.0}
settle: 1.0
engine: forward
estimator: alpha
smoothing: {sigma: 0.3, directions: 2}
steps: 5
batch: 256
lr: 0.15
clip: 1.0
checkpoint_every: 1
seed: 0
validation: {rollouts: 512, seed: 500, every: 1}
eval: {rollouts: 1024, seed: 1000}
search: {grid: ["controller.K1g[2]", controller.K2g], population: 5, hybrid: true}  # λ = 5: 5 generations of 5 × 256 are the 6,400 exactly
