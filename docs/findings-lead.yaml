# docs/results.md's bullets on a_f's force-rate lead (hicjax report --update docs/results.md)
- >-
  **Fibrotic necks** (2-core CPU, 48 paired scenarios, seed 20270101): the controller's own crossings of 20 N in
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead0 neck_over_controller>0}} rollouts without the lead,
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead20 neck_over_controller>0}} at 20 ms and
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead40 neck_over_controller>0}} at 40 ms
  ({{wilson docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz neck_over_controller>0 / variant=stiff_lead40}}); any-cause
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead0 time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead40 time_neck_over_limit>0}}; completed scans
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead0 scan_complete=True}} →
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead40 scan_complete=True}}; would stop
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead0 would_stop=True}} →
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead40 would_stop=True}}; passive with the books closed
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead40 passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-cpu/force-lead/stiff-rollouts.csv.xz variant=stiff_lead40}}.
- >-
  **The default mix** (same machine and seed, 48 paired scenarios): the controller's own crossings
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead0 neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead40 neck_over_controller>0}}, any-cause
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead0 time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead40 time_neck_over_limit>0}}, would stop
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead40 would_stop=True}}, passive with the books closed
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead40 passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-cpu/force-lead/mix-rollouts.csv.xz variant=mix_lead40}}: too few crossings at this n to tell.
