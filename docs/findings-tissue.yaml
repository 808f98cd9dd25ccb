# docs/results.md's bullets on the neck's tissue as the probe–neck contact (hicjax report --update docs/results.md)
- >-
  **No drop-outs** (10,240 rollouts per variant, one H100, paired on the same scenarios): on the default mix
  {{sum docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz contact_dropouts variant=default}} drop-outs in {{sum docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz contact_time variant=default}} s of contact
  with MuJoCo's contact, {{sum docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz contact_dropouts variant=default}} in {{sum docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz contact_time variant=default}} s with
  the tissue as the contact; on fibrotic necks {{sum docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz contact_dropouts variant=stiff_neck}} →
  {{sum docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz contact_dropouts variant=stiff_neck}}.
- >-
  **The default mix, counted as the patient feels it**: any-cause crossings of 20 N
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=default time_neck_over_limit>0}} → {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default time_neck_over_limit>0}}
  ({{wilson docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz time_neck_over_limit>0 / variant=default}}), the controller's own
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=default neck_over_controller>0}} → {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz neck_over_controller>0 / variant=default}}), the ideal-force floor
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=default time_floor_over>0}} → {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default time_floor_over>0}}; would stop
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=default would_stop=True}} → {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default would_stop=True}}
  ({{wilson docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz would_stop=True / variant=default}}; by the reflex {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default stop_reflex=True}}, by
  the torque rate {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default stop_rate=True}}); passive with the books closed
  {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default passive=True books_closed=True}} of {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default}}.
- >-
  **Where the controller's own crossings went up: the stiffest necks.** Of the mix's necks stiffer than 6 × nominal
  ({{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default neck_stiffness>6}} rollouts) the controller crossed in
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=default neck_stiffness>6 neck_over_controller>0}} before and
  {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=default neck_stiffness>6 neck_over_controller>0}} now; on the fibrotic population
  ({{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=stiff_neck}} rollouts, {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=stiff_neck neck_stiffness>6}} of them stiffer than 6 ×)
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=stiff_neck neck_over_controller>0}} → {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=stiff_neck neck_over_controller>0}} in all,
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=stiff_neck neck_stiffness>6 neck_over_controller>0}} →
  {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=stiff_neck neck_stiffness>6 neck_over_controller>0}} above 6 ×; completed scans there
  {{count docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz variant=stiff_neck neck_stiffness>6 scan_complete=True}} → {{count docs/runs/2026-12-25-h100-contact/contact-rollouts.csv.xz variant=stiff_neck neck_stiffness>6 scan_complete=True}}.
