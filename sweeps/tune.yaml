# The tuning problem of the mission on one GPU: main- and null-space gains per axis group, the intention
# thresholds r_h, r_b, f_0, tau_0, the per-factor exponents of b(s) and Algorithm 1's thresholds, on the
# default interaction mix (12 s rollouts that finish the scan).  The objective is the normalized
# safety-quality trade-off of hicjax/objective.py (TERM_DOCS): each term is its metric over a tolerance,
# hard limits (patient force limit, Franka's stop rate, joint limits) weigh 10, and the selection also
# counts their events.  The thresholds move only discrete mode switches: their gradient is estimated
# zeroth-order (estimator: mixed), every other parameter's pathwise (forward mode).
#   hicjax tune sweeps/tune.yaml          # gradient, then random, grid and CMA-ES at the same env-steps
base: configs/default.yaml
params:
  controller.K1g[0:2]: {bounds: [0.4, 2.5]}   # scale on 1500 N/m (x, y)
  controller.K1g[2]: {bounds: [0.4, 2.5]}     # scale on 1500 N/m (z, the probe axis)
  controller.K1g[3:6]: {bounds: [0.4, 2.5]}   # scale on 100 N m/rad
  controller.K2g: {bounds: [10.0, 200.0]}     # [N m/rad]
  factors.r_h: {bounds: [0.04, 0.25]}         # [m]
  factors.r_b: {bounds: [0.04, 0.25]}         # [m]
  factors.f_0: {bounds: [6.0, 30.0]}          # [N]
  factors.tau_0: {bounds: [0.5, 10.0]}        # [N m]
  factors.p_scale[0]: {bounds: [0.4, 2.0]}    # exponent of a_h: 6 x scale
  factors.p_scale[1]: {bounds: [0.4, 2.0]}    # a_p
  factors.p_scale[2]: {bounds: [0.4, 2.0]}    # a_f
  factors.p_scale[3]: {bounds: [0.4, 2.0]}    # a_n
  factors.p_scale[4]: {bounds: [0.4, 2.0]}    # a_b
  thresholds.a_ft: {bounds: [0.2, 0.8]}
  thresholds.a_nt: {bounds: [0.2, 0.8]}
  thresholds.a_bt: {bounds: [0.2, 0.8]}
  thresholds.eps: {bounds: [0.005, 0.05]}     # [m]
settle: 1.0
engine: forward
estimator: mixed
smoothing: {sigma: 0.3, directions: 2}
steps: 24
batch: 256
lr: 0.1
clip: 1.0
checkpoint_every: 1
seed: 0
validation: {rollouts: 256, seed: 500, every: 4}
eval: {rollouts: 1024, seed: 1000}
search: {grid: ["controller.K1g[2]", controller.K2g], population: 0}
