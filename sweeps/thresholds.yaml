# Random search over the intention thresholds and the shape of b(s) = 1/(1+s^p): 48 points drawn
# jointly (zip of independent draws), 8 randomized rollouts of 6 s each.  GPU-sized (384 rollouts);
# on a 2-core CPU expect about 15 minutes.
base: configs/default.yaml
overrides: {scenario.duration: 6.0}
axes:
  factors.r_h: {uniform: [0.05, 0.20], n: 48}      # hand-probe distance scale [m]
  factors.r_b: {uniform: [0.06, 0.24], n: 48}      # hand-arm distance scale [m]
  factors.f_0: {uniform: [8.0, 20.0], n: 48}       # contact force threshold [N]
  factors.tau_0: {loguniform: [1.0, 10.0], n: 48}  # null-space torque threshold [N m]
  factors.p: {uniform: [2.0, 12.0], n: 48}         # exponent of b(s)
combine: zip
rollouts: 8
seed: 1
objective: {metric: scan_force_rms_err, goal: min}
chunk: 128
