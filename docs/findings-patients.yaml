# docs/results.md's bullets on the patients sweep of 2026-12-24 (hicjax report --update docs/results.md)
- >-
  **Any-cause crossings of 20 N by the force's magnitude**: the default mix
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=default time_neck_over_limit>0}} of
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=default}}
  ({{wilson docs/runs/2026-12-24-cpu/patients/rollouts.csv time_neck_over_limit>0 / variant=default}}), healthy necks
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=healthy time_neck_over_limit>0}}, fibrotic necks
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=stiff_neck time_neck_over_limit>0}}
  ({{wilson docs/runs/2026-12-24-cpu/patients/rollouts.csv time_neck_over_limit>0 / variant=stiff_neck}}); the
  controller's own: {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=default neck_over_controller>0}},
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=healthy neck_over_controller>0}} and
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=stiff_neck neck_over_controller>0}}; the
  ideal-force floor (the target pressed along the probe axis plus the patient's share along the contact's normal,
  the magnitude of their sum over the limit while scanning):
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=default time_floor_over>0}},
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=healthy time_floor_over>0}} and
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=stiff_neck time_floor_over>0}}.
- >-
  **Stops with the reflex counted**: the default mix would stop a Panda in
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=default would_stop=True}} rollouts
  ({{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=default stop_reflex=True}} by the reflex at the
  deployment's thresholds), in
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=franka_ros_reflex would_stop=True}} at franka_ros's
  ({{wilson docs/runs/2026-12-24-cpu/patients/rollouts.csv would_stop=True / variant=franka_ros_reflex}}), fibrotic
  necks in {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=stiff_neck would_stop=True}}.  Passive
  with the books closed:
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv passive=True books_closed=True}} of
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv}}.
- >-
  **Contact drop-outs**: {{sum docs/runs/2026-12-24-cpu/patients/rollouts.csv contact_dropouts variant=healthy}} in
  {{sum docs/runs/2026-12-24-cpu/patients/rollouts.csv contact_time variant=healthy}} s of contact on healthy necks,
  {{sum docs/runs/2026-12-24-cpu/patients/rollouts.csv contact_dropouts variant=stiff_neck}} in
  {{sum docs/runs/2026-12-24-cpu/patients/rollouts.csv contact_time variant=stiff_neck}} s on fibrotic ones (1 ms
  a cycle; the goal is ≤ 1 per 10,000 cycles, 10 s): the contact model is not yet changed.
