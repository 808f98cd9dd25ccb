# docs/results.md's bullets on a_f's force-rate lead on the GPU (hicjax report --update docs/results.md)
- >-
  **The default mix** (one NVIDIA H100, 10,240 paired rollouts of seed 20270102): any-cause crossings of 20 N
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=no_lead time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default time_neck_over_limit>0}}
  ({{wilson docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz time_neck_over_limit>0 / variant=default}}) against the ideal-force floor's
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default time_floor_over>0}}
  ({{wilson docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz time_floor_over>0 / variant=default}}); the controller's own
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=no_lead neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz neck_over_controller>0 / variant=default}}; with a head turn
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default neck_over_controller>0 turn=True}}, on necks stiffer than 6 × nominal
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=no_lead neck_over_controller>0 neck_stiffness>6}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default neck_over_controller>0 neck_stiffness>6}}); would stop
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=no_lead would_stop=True}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default would_stop=True}}
  ({{wilson docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz would_stop=True / variant=default}}; by the reflex
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default stop_reflex=True}}); completed scans
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=no_lead scan_complete=True}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default scan_complete=True}}; drop-outs
  {{sum docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz contact_dropouts variant=default}}; passive with the books closed
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=default}}.
- >-
  **Fibrotic necks** (same call, 10,240 paired rollouts): any-cause
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck_no_lead time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck time_neck_over_limit>0}} (the floor
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck time_floor_over>0}}); the controller's own
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck_no_lead neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz neck_over_controller>0 / variant=stiff_neck}}; with a head turn
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck neck_over_controller>0 turn=True}}); would stop
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck_no_lead would_stop=True}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck would_stop=True}}; completed scans
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck_no_lead scan_complete=True}} →
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck scan_complete=True}}; drop-outs
  {{sum docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz contact_dropouts variant=stiff_neck}}; passive with the books closed
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz variant=stiff_neck}}.
