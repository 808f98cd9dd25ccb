# The contest's third problem: the defaults asked for a 15 N press (scenario.target_force and the objective's
# target), the quality end of a heavier scan; the force limit stays 20 N, so the margin is 5 N, not 10 N.
#   hicjax contest sweeps/tune_press15.yaml
base: configs/default.yaml
overrides:
  scenario.duration: 6.0
  scenario.scan_T: 4.0
  scenario.scan_length: 0.03
  scenario.target_force: 15.0
params:
  controller.K1g[2]: {bounds: [0.4, 2.5]}                # scale on 1500 N/m (z, the probe axis)
  controller.K2g: {bounds: [10.0, 200.0]}              # [N m/rad]
  factors.f_0: {bounds: [6.0, 30.0]}                    # [N]
  factors.p_scale[2]: {bounds: [0.4, 2.0]}               # exponent of a_f: 6 x scale
target_force: 15.0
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
