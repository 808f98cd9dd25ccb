# A controller that yields to a sneeze (docs/results.md, 2026-12-25): the stiffness filter's fall (its time
# constant while the applied stiffness softens toward the schedule's target) at 30 ms against 5 ms, on the default
# mix and on fibrotic necks (scenario.neck_population: stiff_neck), paired on common random numbers.  `default` is
# the default controller as it was then (30 ms; 15 ms since).  The latency
# of each link from the force's rise to k_d1's attenuation: python scripts/sneeze_latency.py.
# On the CPU: hicjax sweep sweeps/yield.yaml --rollouts 96.
base: configs/default.yaml
variants:
  default: {controller.stiffness_filter: 0.03}
  fast_fall: {controller.stiffness_filter: 0.005}
  stiff_neck: {scenario.neck_population: stiff_neck, controller.stiffness_filter: 0.03}
  stiff_neck_fast_fall: {scenario.neck_population: stiff_neck, controller.stiffness_filter: 0.005}
rollouts: 1024
seed: 20261225
objective: {metric: time_neck_over_limit, goal: min}
