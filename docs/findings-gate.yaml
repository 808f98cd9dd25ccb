# docs/results.md's bullets on recovery's descent gate (hicjax report --update docs/results.md)
- >-
  **The default mix** (one NVIDIA H200, 10,240 paired rollouts of seed 20270103): the controller's own crossings of
  20 N {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=no_gate neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz neck_over_controller>0 / variant=default}}); any-cause
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=no_gate time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default time_neck_over_limit>0}}
  ({{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz time_neck_over_limit>0 / variant=default}}), the floor
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=no_gate time_floor_over>0}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default time_floor_over>0}}; would stop
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=no_gate would_stop=True}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default would_stop=True}}
  ({{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz would_stop=True / variant=default}}; by the reflex
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default stop_reflex=True}}); completed scans
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=no_gate scan_complete=True}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default scan_complete=True}}; drop-outs
  {{sum docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz contact_dropouts variant=default}}; passive with the books closed
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default}}.
- >-
  **Fibrotic necks** (same call, 10,240 paired rollouts): the controller's own
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck_no_gate neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz neck_over_controller>0 / variant=stiff_neck}}); any-cause
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck_no_gate time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck time_neck_over_limit>0}} (the floor
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck time_floor_over>0}}); would stop
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck_no_gate would_stop=True}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck would_stop=True}}; completed scans
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck_no_gate scan_complete=True}} →
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck scan_complete=True}}; passive with the books closed
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=stiff_neck}}.
