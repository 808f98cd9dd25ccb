# docs/results.md's bullets on what the collision reflex's stops are made of (hicjax report --update docs/results.md)
- >-
  **The default mix's stops, rerun** (2-core CPU, the {{count docs/runs/2026-12-25-cpu/stops-patient/default.csv variant=default}}
  rollouts of seed 20270103 that the H200 run stopped, every one of them the reflex): the rerun stops
  {{count docs/runs/2026-12-25-cpu/stops-patient/default.csv would_stop=True}}; in
  {{count docs/runs/2026-12-25-cpu/stops-patient/default.csv would_stop=True neck_patient_peak>40}} of them the
  patient's share alone, the force a perfectly compliant arm would feel, exceeds the reflex's 40 N, and in
  {{count docs/runs/2026-12-25-cpu/stops-patient/default.csv would_stop=True neck_patient_peak>35}} it exceeds 35 N;
  its largest is {{max docs/runs/2026-12-25-cpu/stops-patient/default.csv neck_patient_peak 1 would_stop=True}} N.
- >-
  **Fibrotic necks' stops, rerun** (the first {{count docs/runs/2026-12-25-cpu/stops-patient/stiff_neck.csv variant=stiff_neck}}
  in index order of the same run's 453): the rerun stops
  {{count docs/runs/2026-12-25-cpu/stops-patient/stiff_neck.csv would_stop=True}}; the patient's share alone exceeds
  40 N in {{count docs/runs/2026-12-25-cpu/stops-patient/stiff_neck.csv would_stop=True neck_patient_peak>40}} of
  them and 35 N in {{count docs/runs/2026-12-25-cpu/stops-patient/stiff_neck.csv would_stop=True neck_patient_peak>35}}.
