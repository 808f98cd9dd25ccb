# Which mechanism leaves rollouts of the default mix that would stop a real Panda: the tank's size and refill,
# the avoiding set-point, the handover time (common random numbers, seed 11 as the acceptance run).  On one GPU:
#   hicjax sweep sweeps/stops.yaml --rollouts 3072      (docs/design.md §6: 221 M env-steps in 100 s on an H200)
base: configs/default.yaml
variants:
  default: {}
  no_tank: {tank.enabled: false}
  big_tank: {tank.T0: 10.0, tank.T_max: 20.0}
  sigma_1: {tank.sigma: 1.0}
  no_avoiding: {modes.delta: 0.0}
  handover_03: {modes.handover_time: 0.3}
seed: 11
