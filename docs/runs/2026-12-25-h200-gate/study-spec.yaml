digest: 7840cc0d3fbc835d
base_config:
  controller:
    K1g:
    - 1500.0
    - 1500.0
    - 1500.0
    - 100.0
    - 100.0
    - 100.0
    K2g: 50.0
    damping: paper
    zeta: 1.0
    tau_d: true
    cancel_external: false
    friction_comp: true
    stiffness_filter: 0.015
    stiffness_rise: 0.1
    velocity_filter: 0.01
    limit_margin: 0.2
    limit_stiffness: 100.0
    limit_damping: 10.0
    damping_rate: 500.0
    null_space: dynamic
  factors:
    p: 6.0
    p_scale:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    r_h: 0.1
    r_b: 0.12
    r_p: 0.09
    x_top: 0.08
    x_bottom: -0.08
    f_0: 12.0
    tau_0: 3.0
    f_lead: 0.04
  thresholds:
    a_ht: 0.5
    a_pt: 0.5
    a_ft: 0.5
    a_nt: 0.5
    a_bt: 0.5
    eps: 0.02
  modes:
    delta: 0.0008
    x2d_return: 0.8
    T_rec: 1.5
    recovery_speed: 0.12
    approach_speed: 0.05
    approach_clearance: 0.005
    replan_error: 0.02
    descent_gate: true
    handover_time: 0.1
    stiffness_law: default
    an_compliance: true
    condition: c_precedence
    switching: smooth
  tank:
    enabled: true
    T0: 5.0
    T_max: 10.0
    T_min: 0.1
    sigma: 0.5
    band: 1.0
    rise: 0.1
  robot:
    rate_limit: true
    tau_rate_max: 999.999
    dq_max:
    - 2.175
    - 2.175
    - 2.175
    - 2.175
    - 2.61
    - 2.61
    - 2.61
    reflex_tau:
    - 40.0
    - 40.0
    - 36.0
    - 36.0
    - 32.0
    - 28.0
    - 24.0
    reflex_force: 40.0
  sensing:
    tau_e: observer
    observer_gain: 100.0
    camera_rate: 30.0
    camera_latency: 0.02
    camera_noise: 0.003
    ft_noise: 0.2
    ft_torque_noise: 0.005
    ft_cutoff: 30.0
    f_rate_filter: 0.01
  faults:
    ft_dropout_rate: 0.0
    ft_dropout_duration:
    - 0.005
    - 0.2
    ft_dropout_zero: 0.5
    ft_range: 0.0
    ft_drift: 0.0
    ft_spike_rate: 0.0
    ft_spike_size: 5.0
    cmd_miss: 0.0
    cmd_burst_rate: 0.0
    cmd_burst_duration:
    - 0.002
    - 0.03
    cam_loss_rate: 0.0
    cam_loss_duration:
    - 0.1
    - 0.5
    cam_late_rate: 0.0
    cam_late_duration:
    - 0.1
    - 1.0
    cam_late_extra: 0.2
    cam_ghost_rate: 0.0
    cam_ghost_duration:
    - 0.1
    - 0.5
    cam_ghost_distance: 0.05
    tau_noise: 0.0
    tau_bias: 0.0
  scenario:
    duration: 12.0
    known_at:
    - 0.2
    - 0.5
    scan_T: 8.0
    scan_length: 0.06
    target_force: 10.0
    solver_iterations: 1
    force_limit: 20.0
    path_depth: 0.0
    push:
      prob: 0.3
      onset:
      - 1.5
      - 4.0
      duration:
      - 0.3
      - 0.8
      magnitude:
      - 5.0
      - 15.0
    sway:
      prob: 0.3
      onset:
      - 1.0
      - 3.0
      duration:
      - 1.0
      - 3.0
      magnitude:
      - 0.003
      - 0.01
    lean:
      prob: 0.3
      onset:
      - 1.5
      - 4.0
      duration:
      - 0.8
      - 1.5
      magnitude:
      - 0.01
      - 0.02
    turn:
      prob: 0.2
      onset:
      - 1.5
      - 4.0
      duration:
      - 0.6
      - 1.2
      magnitude:
      - 0.08
      - 0.12
    sneeze:
      prob: 0.2
      onset:
      - 1.5
      - 4.5
      duration:
      - 0.15
      - 0.3
      magnitude:
      - 0.01
      - 0.02
    grasp:
      prob: 0.25
      onset:
      - 1.5
      - 3.5
      duration:
      - 1.0
      - 2.0
      magnitude:
      - 0.03
      - 0.08
    approach:
      prob: 0.3
      onset:
      - 1.0
      - 4.0
      duration:
      - 0.8
      - 1.5
      magnitude:
      - 0.02
      - 0.05
    contact:
      prob: 0.3
      onset:
      - 1.0
      - 4.5
      duration:
      - 0.5
      - 1.0
      magnitude:
      - 10.0
      - 40.0
    randomize_model: true
    neck_population: mixed
    neck_healthy_sd: 0.305
    neck_healthy_range:
    - 0.4
    - 1.6
    neck_fibrotic_range:
    - 3.6
    - 8.4
    neck_fibrotic_fraction: 0.1
    neck_damping: 10.0
  run:
    rollouts: 8
    seed: 0
    stride: 10
    strategy: auto
    physics: jax
    warp_graph: auto
axes:
  variant:
  - default
  - previous
  - literal
  - hard_switching
  - no_tau_d
  - kinematic_null
  - paper_stiffness
  - cancel_external
  - no_tank
  - no_force_lead
  - no_descent_gate
  - prior_work
  - no_avoiding
  - no_an_compliance
  - or_grouped
  - tuned
  - franka_ros_reflex
combine: grid
rollouts: 1024
seed: 11
objective:
  metric: scan_force_rms_err
  goal: min
points:
- variant: default
- variant: previous
- variant: literal
- variant: hard_switching
- variant: no_tau_d
- variant: kinematic_null
- variant: paper_stiffness
- variant: cancel_external
- variant: no_tank
- variant: no_force_lead
- variant: no_descent_gate
- variant: prior_work
- variant: no_avoiding
- variant: no_an_compliance
- variant: or_grouped
- variant: tuned
- variant: franka_ros_reflex
variants:
  default: {}
  previous:
    modes.approach_speed: 0.0
    modes.replan_error: 0.0
    controller.damping_rate: 0.0
    modes.descent_gate: false
  literal:
    modes.handover_time: 0.0
    controller.stiffness_filter: 0.0
    controller.velocity_filter: 0.0
    factors.f_lead: 0.0
    modes.descent_gate: false
    robot.rate_limit: false
    modes.approach_speed: 0.0
    modes.replan_error: 0.0
    controller.damping_rate: 0.0
  hard_switching:
    modes.switching: hard
    modes.handover_time: 0.0
    controller.stiffness_filter: 0.0
    controller.damping_rate: 0.0
  no_tau_d:
    controller.tau_d: false
  kinematic_null:
    controller.null_space: kinematic
  paper_stiffness:
    modes.stiffness_law: paper
  cancel_external:
    controller.cancel_external: true
  no_tank:
    tank.enabled: false
  no_force_lead:
    factors.f_lead: 0.0
  no_descent_gate:
    modes.descent_gate: false
  prior_work:
    modes.stiffness_law: per_mode
    modes.handover_time: 0.0
    controller.stiffness_filter: 0.0
    controller.damping_rate: 0.0
  no_avoiding:
    modes.delta: 0.0
  no_an_compliance:
    modes.an_compliance: false
  or_grouped:
    modes.condition: or_grouped
  tuned:
    controller.K1g:
    - 1500.0
    - 1500.0
    - 3235.29
    - 100.0
    - 100.0
    - 100.0
    controller.K2g: 32.63
    factors.f_0: 12.69
    factors.r_h: 0.07545
    factors.p_scale:
    - 1.0
    - 1.0
    - 1.0187
    - 1.0
    - 1.0
    thresholds.a_ft: 0.4779
  franka_ros_reflex:
    robot.reflex_tau:
    - 20.0
    - 20.0
    - 18.0
    - 18.0
    - 16.0
    - 14.0
    - 12.0
    robot.reflex_force: 20.0
