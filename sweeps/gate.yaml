# The default controller (recovery's descent gate on, modes.descent_gate) against the same without the gate, on the
# default mix and on fibrotic necks, paired (scripts/gpu_safety_study.sh gate: 10,240 rollouts per variant).
# On the CPU: hicjax sweep sweeps/gate.yaml --rollouts 32 (4 × 32 rollouts of 12 s, about 6 min).
base: configs/default.yaml
variants:
  no_gate: {modes.descent_gate: false}
  default: {}
  stiff_neck_no_gate: {scenario.neck_population: stiff_neck, modes.descent_gate: false}
  stiff_neck: {scenario.neck_population: stiff_neck}
seed: 20270103
objective: {metric: time_neck_over_limit, goal: min}
