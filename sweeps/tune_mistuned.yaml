# The contest's first problem: the default interaction mix from a mistuned start (params.init), as a user who
# copied gains from another setup would have them: a probe-axis stiffness of 3,300 N/m (2.2 × ours, a
# free-space pose controller's), K2g 150 N m/rad (a null-space task held stiffly), the contact-force threshold
# f_0 at 25 N (a setup scanning up to 30 N) and a_f's exponent halved (3: the main task softens late and
# slowly).  How far that start is from the defaults: docs/results.md ("The tuning contest").
#   hicjax contest sweeps/tune_mistuned.yaml              # gate, then every method × 4 seeds (a GPU's work)
#   hicjax contest sweeps/tune_mistuned.yaml --gate-only  # the gate alone
base: configs/default.yaml
overrides:
  scenario.duration: 6.0
  scenario.scan_T: 4.0
  scenario.scan_length: 0.03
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
