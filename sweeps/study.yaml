# The study (README "Results"): the controller against its baselines and ablations on the default scenario
# mix (every interaction type at random, randomized models), one point per variant, on common random numbers
# (rollout r of every variant sees the same scenario).  On a GPU: hicjax sweep sweeps/study.yaml --chunk 8192.
# The default runs as a real Panda allows (libfranka's torque-rate limiter on), with the set-point handover,
# the stiffness filter and the damping-velocity filter, a_f led by the force's rate, a recovery that lands on the
# neck at a bounded speed, restarts from the probe's pose when pushed off and waits above a turned neck, and a
# rate-bounded damping; "previous" is the controller before the landing, the restart, the wait and the rate bound; "literal" is the paper's law switching set-points and stiffness at once, unfiltered and unled, on
# a robot without the limiter (its raw command is what would stop the robot).  The variants whose stiffness steps
# (literal, hard_switching, prior_work) run without the rate-bounded damping, which cannot follow a step: with it,
# hard switching left a joint's range in 13 of 32 rollouts, 4 without it (sweeps/hard_switching.yaml).
base: configs/default.yaml
variants:
  default: {}
  previous: {modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0, modes.descent_gate: false}
  literal: {modes.handover_time: 0.0, controller.stiffness_filter: 0.0, controller.velocity_filter: 0.0,
            factors.f_lead: 0.0, modes.descent_gate: false, robot.rate_limit: false, modes.approach_speed: 0.0, modes.replan_error: 0.0, controller.damping_rate: 0.0}
  hard_switching: {modes.switching: hard, modes.handover_time: 0.0, controller.stiffness_filter: 0.0,
                   controller.damping_rate: 0.0}  # thresholded factors, stiffness switched in one cycle
  no_tau_d: {controller.tau_d: false}                # no dynamic decoupling compensation
  kinematic_null: {controller.null_space: kinematic} # projector I - J1^T J1^T+ and C qd, as common impedance controllers
  paper_stiffness: {modes.stiffness_law: paper}      # the printed K1 = (1-a_h)(1-a_f)(1-a_p) K1g
  cancel_external: {controller.cancel_external: true} # the printed law's -tau_e
  no_tank: {tank.enabled: false}
  no_force_lead: {factors.f_lead: 0.0}               # a_f reads the force alone, as the paper's (no rate lead)
  no_descent_gate: {modes.descent_gate: false}       # a recovery off the neck keeps a low start and does not wait
  prior_work: {modes.stiffness_law: per_mode, modes.handover_time: 0.0, controller.stiffness_filter: 0.0,
               controller.damping_rate: 0.0}  # one fixed impedance per mode, switched with it
  no_avoiding: {modes.delta: 0.0}                     # x2d does not move away from an approaching hand
  no_an_compliance: {modes.an_compliance: false}     # K2 does not drop when the doctor touches the arm
  or_grouped: {modes.condition: or_grouped}          # Algorithm 1's task test read as A and (B or C)
  tuned: {controller.K1g: [1500.0, 1500.0, 3235.29, 100.0, 100.0, 100.0], controller.K2g: 32.63, factors.f_0: 12.69,
          factors.r_h: 0.07545, factors.p_scale: [1.0, 1.0, 1.0187, 1.0, 1.0], thresholds.a_ft: 0.4779}  # the 2026-12-21 contest's CMA-ES + gradient candidate, not shipped (docs/results.md)
  franka_ros_reflex: {robot.reflex_tau: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0], robot.reflex_force: 20.0}  # franka_ros's default collision reflex, not the deployment's
rollouts: 1024
seed: 11
objective: {metric: scan_force_rms_err, goal: min}
