# MuJoCo Warp against MJX's JAX implementation on the 12 s default mix, paired on common random numbers (rollout r
# of both variants is the same scenario): RMS scan-force error, neck crossings, would-stop and passivity within
# their paired intervals before run.physics: auto may pick Warp for forward runs.  On one GPU:
#   bash scripts/gpu_warp.sh
base: configs/default.yaml
variants:
  jax: {}
  warp: {run.physics: warp}
rollouts: 1024
seed: 20261228
objective: {metric: scan_force_rms_err, goal: min}
