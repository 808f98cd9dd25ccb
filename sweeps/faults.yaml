# Faults a real setup meets (hicjax/sim/faults.py), each alone at its default rate and all together, paired
# against no faults on the default 12 s mix (rollout r of every variant is the same scenario, model and sensor
# noise; only the faults differ).  The default rates (per minute of scanning, sizes from the config):
#   F/T dropout 2/min of 5–200 ms (half of them reading zero, half frozen); saturation at ±35 N per axis (the Fz
#   range of an ATI Nano17 SI-25-0.25); bias drift 0.5 N/min; spikes 6/min of 5 N;
#   lost torque commands: 0.1 % of cycles at random and 1 burst/min of 2–30 ms (20 in a row stop a Panda);
#   camera outages 2/min of 0.1–0.5 s; latency spikes 2/min of 0.1–1 s, their frames 0.2 s late; a ghost hand 1/min of 0.1–0.5 s at 5 cm from the TCP;
#   joint-torque sensing noise 0.1 N m and a per-joint bias of std 0.3 N m in the torques the observer reads.
# On one GPU at 10,240 rollouts per variant: bash scripts/gpu_faults.sh (resumes across calls).
base: configs/default.yaml
variants:
  none: {}
  ft_dropout: {faults.ft_dropout_rate: 2.0}
  ft_saturation: {faults.ft_range: 35.0}
  ft_drift: {faults.ft_drift: 0.5}
  ft_spikes: {faults.ft_spike_rate: 6.0}
  cmd_loss: {faults.cmd_miss: 0.001, faults.cmd_burst_rate: 1.0}
  cam_loss: {faults.cam_loss_rate: 2.0}
  cam_late: {faults.cam_late_rate: 2.0}
  cam_ghost: {faults.cam_ghost_rate: 1.0}
  tau_sensing: {faults.tau_noise: 0.1, faults.tau_bias: 0.3}
  all: {faults.ft_dropout_rate: 2.0, faults.ft_range: 35.0, faults.ft_drift: 0.5, faults.ft_spike_rate: 6.0,
        faults.cmd_miss: 0.001, faults.cmd_burst_rate: 1.0, faults.cam_loss_rate: 2.0, faults.cam_late_rate: 2.0,
        faults.cam_ghost_rate: 1.0, faults.tau_noise: 0.1, faults.tau_bias: 0.3}
rollouts: 10240
seed: 20261228
objective: {metric: time_neck_over_limit, goal: min}
chunk: 5120
