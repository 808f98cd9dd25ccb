# A contest problem at the quality end: the mistuned start of tune_mistuned.yaml (params.init) scanning a quiet
# patient: no push, sway, lean, turn or sneeze, no doctor, healthy necks.  What is left to find is the scan's
# force accuracy and its completion, with scenarios that differ only in the model's draw (the neck's stiffness,
# the probe's mass, the joints' damping) and the scan path: the interaction mix's rare crossings, which make the
# default mix's paired differences heavy-tailed (docs/results.md, "The tuning contest"), are absent.
#   hicjax contest sweeps/tune_quiet.yaml
base: configs/default.yaml
overrides:
  scenario.duration: 6.0
  scenario.scan_T: 4.0
  scenario.scan_length: 0.03
  scenario.neck_population: healthy
  scenario.push.prob: 0.0
  scenario.sway.prob: 0.0
  scenario.lean.prob: 0.0
  scenario.turn.prob: 0.0
  scenario.sneeze.prob: 0.0
  scenario.grasp.prob: 0.0
  scenario.approach.prob: 0.0
  scenario.contact.prob: 0.0
params:
  controller.K1g[2]: {bounds: [0.4, 2.5], init: 2.2}     # scale on 1500 N/m (z, the probe axis)
  controller.K2g: {bounds: [10.0, 200.0], init: 150.0}   # [N m/rad]
  factors.f_0: {bounds: [6.0, 30.0], init: 25.0}         # [N]
  factors.p_scale[2]: {bounds: [0.4, 2.0], init: 0.5}    # exponent of a_f: 6 x scale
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
