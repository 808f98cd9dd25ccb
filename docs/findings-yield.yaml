# docs/results.md's bullets on the sneeze-yield sweeps of 2026-12-25 (hicjax report --update docs/results.md)
- >-
  **Today's default mix counted as the patient feels it** (10,240 rollouts, one H200): any-cause crossings of 20 N
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default time_neck_over_limit>0}} ({{wilson docs/runs/2026-12-25-h200/yield/rollouts.csv.xz time_neck_over_limit>0 / variant=default}}),
  the controller's own {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h200/yield/rollouts.csv.xz neck_over_controller>0 / variant=default}}), the ideal-force floor
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default time_floor_over>0}} ({{wilson docs/runs/2026-12-25-h200/yield/rollouts.csv.xz time_floor_over>0 / variant=default}}); would stop
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default would_stop=True}} ({{wilson docs/runs/2026-12-25-h200/yield/rollouts.csv.xz would_stop=True / variant=default}}), by the reflex
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default stop_reflex=True}}, by the torque rate {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default stop_rate=True}};
  passive with the books closed {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default passive=True books_closed=True}} of
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default}}.  Fibrotic necks: any-cause {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck time_neck_over_limit>0}}
  ({{wilson docs/runs/2026-12-25-h200/yield/rollouts.csv.xz time_neck_over_limit>0 / variant=stiff_neck}}), the controller's own
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck neck_over_controller>0}}, the floor {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck time_floor_over>0}},
  would stop {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck would_stop=True}}.
- >-
  **A 5 ms fall yields, and trips the robot**: any-cause crossings on the default mix
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default time_neck_over_limit>0}} → {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=fast_fall time_neck_over_limit>0}}, the
  controller's own {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=fast_fall neck_over_controller>0}}, on fibrotic necks
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck_fast_fall neck_over_controller>0}}; but the raw command's rate would stop a Panda in
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=fast_fall stop_rate=True}} rollouts of the mix
  ({{wilson docs/runs/2026-12-25-h200/yield/rollouts.csv.xz stop_rate=True / variant=fast_fall}}; {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=default stop_rate=True}} at 30 ms) and
  {{count docs/runs/2026-12-25-h200/yield/rollouts.csv.xz variant=stiff_neck_fast_fall stop_rate=True}} on fibrotic necks.
- >-
  **15 ms is the fastest fall without a torque-rate stop** (3,072 paired rollouts each): torque-rate stops
  {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_20ms stop_rate=True}} at 20 ms, {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_15ms stop_rate=True}} at 15 ms,
  {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_10ms stop_rate=True}} at 10 ms; at 15 ms any-cause crossings
  {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=default time_neck_over_limit>0}} → {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_15ms time_neck_over_limit>0}}
  ({{wilson docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz time_neck_over_limit>0 / variant=fall_15ms}}), the controller's own
  {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=default neck_over_controller>0}} → {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_15ms neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz neck_over_controller>0 / variant=fall_15ms}}), the floor
  {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_15ms time_floor_over>0}}; the RMS scan-force error
  {{paired docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz default fall_15ms scan_force_rms_err}}, completed scans
  {{paired docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz default fall_15ms scan_complete}}, the largest torque rate sent
  {{paired docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz default fall_15ms tau_rate_peak}}; passive with the books closed
  {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_15ms passive=True books_closed=True}} of {{count docs/runs/2026-12-25-h200/yield_fall/rollouts.csv.xz variant=fall_15ms}}.
