# README's findings: each bullet's text by hand, each number a placeholder computed from the raw tables under
# docs/runs/ (hicjax/findings.py lists the ops) when `hicjax report --update README.md` rewrites the region.
- >-
  **Today's default mix as the patient feels it** (one NVIDIA H200, 2026-12-25, the 12 s default mix with fibrotic
  necks in 10 % of rollouts, the neck's force as its magnitude, the reflex a stop, the tissue as the contact, a_f led
  by the force's rate, a recovery that waits above a turned neck; {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default}} rollouts of a
  fresh seed, paired with the same controller without the wait): the neck over 20 N in
  {{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz time_neck_over_limit>0 / variant=default}} of rollouts; the controller's own crossings
  {{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz neck_over_controller>0 / variant=default}} ({{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz neck_over_controller>0 / variant=no_gate}} without
  the wait; on an H100 at another fresh seed, {{wilson docs/runs/2026-12-25-h100-lead/lead-rollouts.csv.xz neck_over_controller>0 / variant=no_lead}} without the lead
  either); would stop a Panda in {{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz would_stop=True / variant=default}} (the collision reflex, on
  impacts and sneezes on fibrotic necks; {{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz would_stop=True / variant=no_gate}} without the wait); completed
  scans {{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz scan_complete=True / variant=default}} ({{wilson docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz scan_complete=True / variant=no_gate}} without the
  wait); passive with the books closed in {{count docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz variant=default passive=True books_closed=True}}; no contact
  drop-out ({{sum docs/runs/2026-12-25-h100-contact/contact_before-rollouts.csv.xz contact_dropouts variant=default}} with MuJoCo's contact on the scenarios
  of another seed, {{sum docs/runs/2026-12-25-h200-gate/gate-rollouts.csv.xz contact_dropouts variant=default}} now)
- >-
  **The patient's 20 N limit** (one NVIDIA H100, 2026-12-22, the 12 s default mix,
  {{count docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz variant=lateral}} rollouts of a fresh seed, paired): the
  controller's own crossings of 20 N fall from
  {{count docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz variant=axial neck_over_controller>0}} rollouts to
  {{count docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz variant=lateral neck_over_controller>0}}
  ({{wilson docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz neck_over_controller>0 / variant=lateral}}) with the
  neck's tissue yielding sideways as well as along its axis (the default then; `scenario.neck_tissue` is retired): they were
  one-cycle impacts on a neck the scene made rigid across its axis.  On the lateral scene it would stop a Panda in
  {{count docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz variant=lateral would_stop=True}} of
  {{count docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz variant=lateral}} rollouts and is passive with the
  books closed in {{count docs/runs/2026-12-22-h100-b/tissue-rollouts.csv.xz variant=lateral passive=True books_closed=True}};
  the landing on the
  neck had earlier cut the controller's longest time over the limit in a rollout from
  {{max docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz neck_over_controller 1000 variant=previous}} to
  {{max docs/runs/2026-12-22-h100/acceptance-rollouts.csv.xz neck_over_controller 1000 variant=default}} ms
- >-
  **Faults** (same card, {{count docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz variant=none}} rollouts per
  fault, paired): no fault moves the controller's crossings or breaks passivity (passive with the books closed in
  {{count docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz passive=True books_closed=True}} of
  {{count docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz}}); stops come only with lost commands
  ({{percent docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz would_stop=True / variant=cmd_loss}} of the
  lost-commands variant's rollouts, {{percent docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz would_stop=True command_lost_run>19 / variant=cmd_loss}}
  after ≥ 20 in a row, libfranka's own stop); ghost hands change the completed scans by
  {{paired docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz none cam_ghost scan_complete}} points, F/T dropouts
  the RMS force error by {{paired docs/runs/2026-12-22-h100-b/faults-rollouts.csv.xz none ft_dropout scan_force_rms_err}} N
- >-
  **The study** (same card, {{count docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz variant=default}} scenarios per
  variant, paired): the paper's literal Algorithm 1 would stop a real Panda in
  {{percent docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz would_stop=True / variant=literal}} of rollouts, hard
  switching in {{percent docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz would_stop=True / variant=hard_switching}},
  per-mode impedances in {{percent docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz would_stop=True / variant=prior_work}},
  the default in {{percent docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz would_stop=True / variant=default}}; the
  energy tank makes the default passive with the books closed
  ({{percent docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz passive=True books_closed=True / variant=default}} of
  rollouts with it, {{percent docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz passive=True books_closed=True / variant=no_tank}}
  without; a stepping law is not, even with it); the
  printed stiffness law goes soft on the neck (RMS scan-force error
  {{paired docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz default paper_stiffness scan_force_rms_err}} N);
  cancelling τ_e presses the neck
  {{paired docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz default cancel_external neck_force_peak}} N harder at
  peak; τ_d off changes the mix's null-space leakage by
  {{paired docs/runs/2026-12-22-h100-b/study-rollouts.csv.xz default no_tau_d null_leakage}} mm (its events are
  gentle; in isolation it keeps the TCP still where the kinematic projector does not: tests/test_controller.py)
- >-
  **Tuning** (one H100, 2026-12-21): no method beats the defaults on held-out scenarios once the five comparisons
  are corrected (Holm); the best, CMA-ES with gradient steps injected,
  {{holm docs/runs/2026-12-21-h100/tune_gpu-evaluation.json cmaes_grad search}}, had more budget than the others and
  a worse scan force, so nothing ships
- >-
  **Does the gradient beat black-box search?** Not answered yet.  A contest now runs only on a problem whose
  gate shows headroom beyond the noise; the first gates (one H100, 2026-12-24, 64 draws × 256 scenarios) fail:
  from a mistuned start the best draw gains 13.4 ± 6.5 (2.1 half-widths of the 5 the gate asks): the objective is
  heavy-tailed (the mix's rare long crossings of the force limit) and varies across the mix's scenarios as much
  as the gain; on fibrotic necks 0.6.  The
  quiet-patient problem (`sweeps/tune_quiet.yaml`) reached 2.1 half-widths on 32 scenarios on a CPU, about 6 at
  256 if its spread holds; its GPU gate and the contests are `scripts/gpu_contest.sh` (docs/results.md, "The
  contest's gates")
