# docs/results.md's count of the one-cycle contact drop-outs (the tissue section); placeholders: hicjax/findings.py
- >-
  With a head turn in every scenario (12 of seed 20261230, `scenario.turn.prob=1`, every cycle recorded), the
  contact drops out for single cycles
  {{sum docs/runs/2026-12-22-cpu-tissue/dropouts-turn-rollouts.csv.xz contact_dropouts variant=lateral}} times in
  {{sum docs/runs/2026-12-22-cpu-tissue/dropouts-turn-rollouts.csv.xz contact_cycles variant=lateral}} cycles in
  contact on the lateral scene and
  {{sum docs/runs/2026-12-22-cpu-tissue/dropouts-turn-rollouts.csv.xz contact_dropouts variant=axial}} times in
  {{sum docs/runs/2026-12-22-cpu-tissue/dropouts-turn-rollouts.csv.xz contact_cycles variant=axial}} on the axial
  one, in {{count docs/runs/2026-12-22-cpu-tissue/dropouts-turn-rollouts.csv.xz variant=lateral contact_dropouts>0}}
  of the 12 lateral rollouts; without a turn (12 scenarios of the same seed, `scenario.turn.prob=0`)
  {{sum docs/runs/2026-12-22-cpu-tissue/dropouts-noturn-rollouts.csv.xz contact_dropouts}} times in
  {{sum docs/runs/2026-12-22-cpu-tissue/dropouts-noturn-rollouts.csv.xz contact_cycles}}, in
  {{count docs/runs/2026-12-22-cpu-tissue/dropouts-noturn-rollouts.csv.xz contact_dropouts>0}} rollouts, all but
  {{count docs/runs/2026-12-22-cpu-tissue/dropouts-noturn-rollouts.csv.xz contact_dropouts>0 sneeze=False}} of them
  with a sneeze.  The drop-outs come with the neck moving under the probe, on either tissue, so they are not the
  lateral spring's; the light tissue mass behind a stiff contact is the candidate cause, not yet tested
