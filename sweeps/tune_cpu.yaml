# sweeps/tune.yaml at a size a 2-core CPU finishes in about half an hour: 6 s rollouts, 6 steps of 4
# scenarios on 5 parameters, validation on 16 scenarios and the held-out comparison on 64 — too few
# scenarios per step for a reliable gradient and too few held out to tell small gains apart: the GPU
# spec is the measurement, this one shows the protocol end to end.
base: configs/default.yaml
overrides:
  scenario.duration: 6.0
  scenario.scan_T: 4.0
  scenario.scan_length: 0.03
params:
  controller.K1g[2]: {bounds: [0.4, 2.5]}
  controller.K2g: {bounds: [10.0, 200.0]}
  factors.f_0: {bounds: [6.0, 30.0]}
  factors.p_scale[2]: {bounds: [0.4, 2.0]}
  thresholds.a_ft: {bounds: [0.2, 0.8]}
settle: 1.0
engine: forward
estimator: mixed
smoothing: {sigma: 0.3, directions: 1}
steps: 6
batch: 4
lr: 0.15
checkpoint_every: 1
seed: 0
validation: {rollouts: 16, seed: 500, every: 2}
eval: {rollouts: 64, seed: 1000}
search: {grid: ["controller.K1g[2]", controller.K2g]}
