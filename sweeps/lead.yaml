# The default controller (a_f led by the force's rate, factors.f_lead = 40 ms) against the same without the lead,
# on the default mix and on fibrotic necks, paired (scripts/gpu_safety_study.sh lead: 10,240 rollouts per variant).
# On the CPU: hicjax sweep sweeps/lead.yaml --rollouts 32 (4 × 32 rollouts of 12 s, about 6 min).
base: configs/default.yaml
variants:
  no_lead: {factors.f_lead: 0.0}
  default: {}
  stiff_neck_no_lead: {scenario.neck_population: stiff_neck, factors.f_lead: 0.0}
  stiff_neck: {scenario.neck_population: stiff_neck}
seed: 20270102
objective: {metric: time_neck_over_limit, goal: min}
