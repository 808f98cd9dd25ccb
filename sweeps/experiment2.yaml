# Experiment 2 randomized (README "Results"): the doctor's hand approaches the elbow while the scan goes on
# (avoiding), later touches it and pushes (contacting); onsets, distances, forces, sides and the models drawn
# at random, the same draws for every variant.  "no_avoiding": x2d does not move away; "no_an_compliance":
# K2 does not drop under the touch.  hicjax sweep sweeps/experiment2.yaml --rollouts 16 on a CPU.
base: configs/experiment2.yaml
overrides:
  scenario.randomize_model: true
  scenario.known_at: [0.2, 0.5]
  scenario.approach: {onset: [2.5, 4.0], duration: [1.5, 2.5], magnitude: [0.01, 0.04]}
  scenario.contact: {onset: [6.5, 7.5], duration: [1.0, 2.0], magnitude: [10.0, 30.0]}
variants:
  default: {}
  no_avoiding: {modes.delta: 0.0}
  no_an_compliance: {modes.an_compliance: false}
rollouts: 256
seed: 5
objective: {metric: null_leakage, goal: min}
