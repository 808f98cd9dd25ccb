# Does one constraint-solver iteration (the default: reverse-mode gradients need it) change the force metrics?
# The default mix at 1 and at 8 iterations of MuJoCo's Newton solver, on common random numbers; the paired
# differences are in paired.csv.  hicjax sweep sweeps/solver.yaml --rollouts 16 on a CPU.
base: configs/default.yaml
variants:
  iterations_1: {}
  iterations_8: {scenario.solver_iterations: 8}
rollouts: 256
seed: 13
objective: {metric: scan_force_rms_err, goal: min}
