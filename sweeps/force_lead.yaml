# The force-rate lead of a_f (factors.f_lead: a_f reads f_z + f_lead * df_z/dt, docs/design.md §3) at 0, 20 and
# 40 ms on fibrotic necks and on the default mix, paired.  On the CPU: hicjax sweep sweeps/force_lead.yaml
# --rollouts 48 (6 × 48 rollouts of 12 s, about 11 min).
base: configs/default.yaml
variants:
  stiff_lead0: {scenario.neck_population: stiff_neck, factors.f_lead: 0.0}
  stiff_lead20: {scenario.neck_population: stiff_neck, factors.f_lead: 0.02}
  stiff_lead40: {scenario.neck_population: stiff_neck, factors.f_lead: 0.04}
  mix_lead0: {factors.f_lead: 0.0}
  mix_lead20: {factors.f_lead: 0.02}
  mix_lead40: {factors.f_lead: 0.04}
seed: 20270101
objective: {metric: time_neck_over_limit, goal: min}
