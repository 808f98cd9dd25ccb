# The default mix's remaining would-stop events are touchdowns: the probe reaching a neck that has moved, at
# recovery's or the scan's approach speed, so the joint velocity jumps and the damping, acting on the velocity
# through controller.velocity_filter (10 ms), ramps the raw command past 1,000 N m/s on joint 4 (2, 4 and 6 in
# one of the two) for 5–7 cycles (the limiter, on, keeps the sent rate at 999.999 N m/s).  The filter's time constant against the
# stop count, on the acceptance run's scenarios (common random numbers).  On one GPU (3 × 10,240 rollouts):
#   STUDY_SPEC=sweeps/touchdown.yaml STUDY_ROLLOUTS=10240 bash scripts/gpu_safety_study.sh study
base: configs/default.yaml
variants:
  default: {}
  velocity_filter_20ms: {controller.velocity_filter: 0.02}
  velocity_filter_40ms: {controller.velocity_filter: 0.04}
seed: 20261221
