# The default study with the parameters that tuning found (hicjax tune sweeps/tune.yaml, seed 0, on one NVIDIA
# H100: the CMA-ES incumbent after 45 candidates × 256 scenarios, picked on the validation batch; on 1,024
# held-out scenarios its objective is 1.21 against the defaults' 1.46, paired difference -0.25 [-0.41, -0.10]).
# Everything else as configs/default.yaml.  The tuning ran on 8 s rollouts of the default mix; this file keeps
# the default 12 s.
run:
  rollouts: 8
  seed: 0
scenario:
  duration: 12.0
controller:
  K1g: [1500.0, 1500.0, 2024.5, 100.0, 100.0, 100.0]  # probe axis x1.350 [N/m, N m/rad]
  K2g: 28.67  # [N m/rad]
factors:
  f_0: 13.04  # [N]
  r_h: 0.2230  # [m]
  p_scale: [1.0, 1.0, 0.7290, 1.0, 1.0]  # a_f's exponent 6 x 0.729
thresholds:
  a_ft: 0.6565
