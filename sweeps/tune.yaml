# The tuning problem on one GPU, sized so that the whole protocol (gradient run, random, grid and CMA-ES at
# the same env-steps, held-out evaluation of every candidate) fits a few 10-minute calls: the default
# interaction mix on 8 s rollouts (a 5 s scan of 37.5 mm; every event's onset lies in 1-4.5 s), 256 scenarios
# per step.  Tuned: the probe-axis and null-space stiffness, the contact-force threshold f_0 and the exponent
# of a_f (how sharply the main task softens under force), the hand-probe distance scale r_h (how early guiding
# softens), pathwise (forward mode); Algorithm 1's force threshold a_ft, which moves only discrete mode
# switches, zeroth-order (estimator: mixed).  The objective is the normalized safety-quality trade-off of
# hicjax/tuning/objective.py (TERM_DOCS): each term its metric over a tolerance, hard limits (patient force limit,
# Franka's stop rate, joint limits) weigh 10, and the selection counts each one's events: a candidate that
# crosses one in more validation rollouts than the defaults is never picked.
#   hicjax tune sweeps/tune.yaml          # gradient, then random, grid and CMA-ES at the same env-steps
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
estimator: mixed
smoothing: {sigma: 0.3, directions: 2}
steps: 10
batch: 256
lr: 0.15
clip: 1.0
checkpoint_every: 1
seed: 0
validation: {rollouts: 256, seed: 500, every: 2}
eval: {rollouts: 1024, seed: 1000}
search: {grid: ["controller.K1g[2]", controller.K2g], population: 0}
# The contest's null control (hicjax contest sweeps/tune.yaml --gate-only): this problem starts at the hand-tuned
# defaults, where the 2026-12-21 contest found nothing to win; its gate must fail.
contest:
  budget: 25600000
  seeds: 4
  gate: {draws: 64, rollouts: 256, seed: 3000, ratio: 5.0}
