# The patient's side of safety (docs/results.md, 2026-12-24): the default mix (necks healthy, fibrotic in 10 %)
# against healthy necks only, fibrotic necks only (scenario.neck_population: stiff_neck) and franka_ros's
# collision reflex instead of the deployment's, paired on common random numbers (rollout r of every variant is
# the same scenario; the populations differ only in the neck's stiffness draw).  Every rollout row carries the
# neck's force both ways (magnitude and probe-axis component), the stop causes and the contact drop-outs.
# On the CPU: hicjax sweep sweeps/patients.yaml --rollouts 24.
base: configs/default.yaml
variants:
  default: {}
  healthy: {scenario.neck_population: healthy}
  stiff_neck: {scenario.neck_population: stiff_neck}
  franka_ros_reflex: {robot.reflex_tau: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0], robot.reflex_force: 20.0}
rollouts: 1024
seed: 20261224
objective: {metric: time_neck_over_limit, goal: min}
