# The gradient's remedies on one GPU: sweeps/tune.yaml's problem with every continuous parameter's gradient the
# α-blend of the pathwise and the zeroth-order estimate on the same scenarios (estimator: alpha; α logged per
# step in history.csv; the threshold a_ft, which acts only through Algorithm 1's comparisons, zeroth-order
# alone), and CMA-ES with three gradient steps injected per generation beside plain CMA-ES (the same pycma and
# seed), random and grid search, each at the gradient's training env-steps (search.hybrid).  5 steps of 256
# scenarios, validated on 512 after each, held out on 1,024.  bash scripts/gpu_tune.sh tune with
# TUNE_SPEC=sweeps/tune_gpu.yaml, resumed over up to three 10-minute calls.  The weightings of the trade-off
# front: tune_quality.yaml, tune_comfort.yaml.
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
