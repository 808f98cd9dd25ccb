# docs/results.md's bullet on the second acceptance's energy books and scan (hicjax report --update docs/results.md)
- >-
  Passive and the books closed in
  {{count docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz passive=True books_closed=True}} of
  {{count docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz}}, the largest tolerance
  {{max docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz passivity_tol 1000}} mJ (`previous`'s; `default`'s
  {{max docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz passivity_tol 1000 variant=default}} mJ);
  {{count docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz failed=True}} failed.  The scan's force and
  completion do not move (RMS error
  {{paired docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz previous default scan_force_rms_err}} N, completion
  {{paired docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz previous default scan_complete}} points): the timed
  first stretch gave back the 25 points the first design lost.
