digest: 23bc0d16185ea911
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
  - damping_lambda
  - stiff_neck
  - stiff_neck_damping_lambda
combine: grid
rollouts: 80
seed: 20270104
objective:
  metric: time_neck_over_limit
  goal: min
points:
- variant: default
- variant: damping_lambda
- variant: stiff_neck
- variant: stiff_neck_damping_lambda
variants:
  default: {}
  damping_lambda:
    controller.damping: lambda
  stiff_neck:
    scenario.neck_population: stiff_neck
  stiff_neck_damping_lambda:
    scenario.neck_population: stiff_neck
    controller.damping: lambda
