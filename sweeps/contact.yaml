# The probe–neck contact's model (docs/design.md §7, "The friction cone"; docs/results.md): the scene's pyramidal
# cone against the elliptic cone at the same solref (22 times softer along the normal) and the elliptic cone made
# as stiff as the pyramid (contact_timeconst 3 ms), on head turns, fibrotic necks and a quiet patient (the press's
# calibration), paired on common random numbers.  Each row counts the contact drop-outs and the one-cycle steps.
#   hicjax sweep sweeps/contact.yaml --rollouts 16     # a CPU's size (about 10 minutes on two cores)
base: configs/default.yaml
variants:
  turned: {scenario.turn.prob: 1.0}
  turned_elliptic: {scenario.turn.prob: 1.0, scenario.friction_cone: elliptic}
  turned_elliptic_stiff: {scenario.turn.prob: 1.0, scenario.friction_cone: elliptic, scenario.contact_timeconst: 0.003}
  fibrotic: {scenario.neck_population: stiff_neck}
  fibrotic_elliptic: {scenario.neck_population: stiff_neck, scenario.friction_cone: elliptic}
  fibrotic_elliptic_stiff: {scenario.neck_population: stiff_neck, scenario.friction_cone: elliptic,
                            scenario.contact_timeconst: 0.003}
  quiet: &quiet {scenario.neck_population: healthy, scenario.push.prob: 0.0, scenario.sway.prob: 0.0,
                 scenario.lean.prob: 0.0, scenario.turn.prob: 0.0, scenario.sneeze.prob: 0.0,
                 scenario.grasp.prob: 0.0, scenario.approach.prob: 0.0, scenario.contact.prob: 0.0}
  quiet_elliptic: {<<: *quiet, scenario.friction_cone: elliptic}
  quiet_elliptic_stiff: {<<: *quiet, scenario.friction_cone: elliptic, scenario.contact_timeconst: 0.003}
rollouts: 256
seed: 20261225
