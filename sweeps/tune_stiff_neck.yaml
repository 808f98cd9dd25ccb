# The contest's second problem: the stiff (fibrotic, after radiotherapy) necks from the defaults: tissue
# stiffness U(3.6, 8.4) × the healthy nominal (scenario.neck_population: stiff_neck; Zheng, Leung & Mak 2000,
# sim/scenario.py).  Stiff contact is where pathwise gradients degrade (Suh et al. 2022): run
#   hicjax gradcheck sweeps/tune_stiff_neck.yaml --diagnose
# first.  The config a user would take from it: configs/stiff-neck.yaml, if the tuned candidate passes the
# shipping rule (docs/results.md, "The tuning contest").
#   hicjax contest sweeps/tune_stiff_neck.yaml
base: configs/default.yaml
overrides:
  scenario.duration: 6.0
  scenario.scan_T: 4.0
  scenario.scan_length: 0.03
  scenario.neck_population: stiff_neck
params:
  controller.K1g[2]: {bounds: [0.4, 2.5]}                # scale on 1500 N/m (z, the probe axis)
  controller.K2g: {bounds: [10.0, 200.0]}              # [N m/rad]
  factors.f_0: {bounds: [6.0, 30.0]}                    # [N]
  factors.p_scale[2]: {bounds: [0.4, 2.0]}               # exponent of a_f: 6 x scale
settle: 1.0
engine: forward
estimator: mixed
smoothing: {sigma: 0.3, directions: 1}
batch: 64            # scenarios per gradient step
lr: 0.15
clip: 1.0
seed: 0
eval: {rollouts: 1024, seed: 1000}      # the held-out set
contest:
  budget: 19200000   # B [env-steps]: 25 CMA-ES generations of λ = 8 on 16 scenarios of 6,000 steps
  gradient_share: 0.5
  seeds: 4
  methods: [pathwise, alpha, random, cmaes, cmaes_grad]
  black_box_batch: 16
  gate: {draws: 64, rollouts: 256, seed: 3000, ratio: 5.0}
  curve: {rollouts: 256, seed: 4000}
  target: {rollouts: 256, seed: 5000}
