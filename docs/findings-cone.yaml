# docs/results.md's bullets on the probe–neck contact's model, 2026-12-24 (hicjax report --update docs/results.md)
- >-
  **The elliptic cone at the scene's solref** (the patients sweep's 128 scenarios per variant rerun with
  `scenario.friction_cone=elliptic`, paired with the pyramid's): drop-outs on the default mix
  {{sum docs/runs/2026-12-24-cpu/patients/rollouts.csv contact_dropouts variant=default}} →
  {{sum docs/runs/2026-12-24-cpu/patients-elliptic/rollouts.csv contact_dropouts variant=default}}, on fibrotic
  necks {{sum docs/runs/2026-12-24-cpu/patients/rollouts.csv contact_dropouts variant=stiff_neck}} →
  {{sum docs/runs/2026-12-24-cpu/patients-elliptic/rollouts.csv contact_dropouts variant=stiff_neck}}; the
  fibrotic necks' crossings of 20 N
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=stiff_neck time_neck_over_limit>0}} →
  {{count docs/runs/2026-12-24-cpu/patients-elliptic/rollouts.csv variant=stiff_neck time_neck_over_limit>0}}
  rollouts and stops
  {{count docs/runs/2026-12-24-cpu/patients/rollouts.csv variant=stiff_neck would_stop=True}} →
  {{count docs/runs/2026-12-24-cpu/patients-elliptic/rollouts.csv variant=stiff_neck would_stop=True}}.
- >-
  **Bought with a softer contact**: on a quiet patient (16 scenarios, healthy necks, no human event) the press
  changes by {{paired docs/runs/2026-12-24-cpu/contact/rollouts.csv quiet quiet_elliptic scan_force_mean}} with
  the elliptic cone (the RMS scan-force error by
  {{paired docs/runs/2026-12-24-cpu/contact/rollouts.csv quiet quiet_elliptic scan_force_rms_err}}): its contact
  takes 4 mm of the design depth at 10 N, the pyramid's 0.18 mm.  Made as stiff as the pyramid
  (`scenario.contact_timeconst=0.003`) the press is back
  ({{paired docs/runs/2026-12-24-cpu/contact/rollouts.csv quiet quiet_elliptic_stiff scan_force_mean}}) and so are
  the drop-outs: with a head turn
  {{sum docs/runs/2026-12-24-cpu/contact/rollouts.csv contact_dropouts variant=turned}} (pyramid),
  {{sum docs/runs/2026-12-24-cpu/contact/rollouts.csv contact_dropouts variant=turned_elliptic}} (elliptic) and
  {{sum docs/runs/2026-12-24-cpu/contact/rollouts.csv contact_dropouts variant=turned_elliptic_stiff}} (elliptic,
  stiff) in 16 rollouts; on fibrotic necks
  {{sum docs/runs/2026-12-24-cpu/contact/rollouts.csv contact_dropouts variant=fibrotic}},
  {{sum docs/runs/2026-12-24-cpu/contact/rollouts.csv contact_dropouts variant=fibrotic_elliptic}} and
  {{sum docs/runs/2026-12-24-cpu/contact/rollouts.csv contact_dropouts variant=fibrotic_elliptic_stiff}}, their
  RMS scan-force error changed by
  {{paired docs/runs/2026-12-24-cpu/contact/rollouts.csv fibrotic fibrotic_elliptic_stiff scan_force_rms_err}} by
  the stiff elliptic contact and by
  {{paired docs/runs/2026-12-24-cpu/contact/rollouts.csv fibrotic fibrotic_elliptic scan_force_rms_err}} by the
  soft one.
