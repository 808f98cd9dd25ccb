# A sweep's end-to-end speed (docs/performance.md): three variants of the default mix × 10,240 rollouts of 12 s,
# every variant traced (one compile, one group of 30,720 items), the chunk from memory.  On one GPU:
# bash scripts/gpu_speed.sh e2e (from a cold compilation cache, then warm; the bench's sweep kind beside it).
base: configs/default.yaml
variants:
  default: {}
  soft_null: {controller.K2g: 20.0}
  early_force: {factors.f_0: 14.0}
rollouts: 10240
seed: 20261224
objective: {metric: scan_force_rms_err, goal: min}
