# docs/results.md's bullet on what the faults cost on the axial scene (hicjax report --update docs/results.md)
- >-
  What the faults cost is time and accuracy, not safety: a ghost hand sends the controller to avoiding,
  {{paired docs/runs/2026-12-22-h100/faults-rollouts.csv.xz none cam_ghost scan_complete}} points of completed
  scans; an F/T dropout (a frozen or zero reading for 5–200 ms) adds
  {{paired docs/runs/2026-12-22-h100/faults-rollouts.csv.xz none ft_dropout scan_force_rms_err}} N of RMS
  scan-force error; saturation at 35 N is never reached by this mix (the neck's largest force is
  {{max docs/runs/2026-12-22-h100/faults-rollouts.csv.xz neck_force_peak 1}} N, its probe-axis component as the
  neck's force was counted then); drift, spikes, camera outages, late frames and joint-torque sensing change
  completion and force by at most 0.02 points and 0.002 N.
