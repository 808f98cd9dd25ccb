# Recovery off the neck (modes.descent_gate: a recovery begun off the neck rises to its hover point and descends only
# once the camera sees the probe over the neck) on fibrotic necks and on the default mix, paired.  On the CPU:
# hicjax sweep sweeps/descent_gate.yaml --rollouts 48 (4 × 48 rollouts of 12 s, about 8 min).
base: configs/default.yaml
variants:
  stiff_no_gate: {scenario.neck_population: stiff_neck, modes.descent_gate: false}
  stiff_gate: {scenario.neck_population: stiff_neck}
  mix_no_gate: {modes.descent_gate: false}
  mix_gate: {}
seed: 20270101
objective: {metric: time_neck_over_limit, goal: min}
