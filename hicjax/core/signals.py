"""What the stages of one control cycle share: the static ``Context`` of a rollout and the ``Signals`` record.

Every stage of the cycle (``rollout.cycle``) has one signature,

    state, sig = stage.step(ctx, state, sp, sig)

with ``ctx`` the rollout's static context (the controller's scene model, the geometry, the RolloutSpec and the
constants taken from them), ``state`` the stage's own state (``None`` for a stateless stage), ``sp`` the
rollout's StudyParams (each stage reads its own part) and ``sig`` the Signals record: what the stages have
computed so far in this cycle, each field written by one stage and read by the later ones.  A stage's ``init``
has the same shape without a state, ``state, sig = stage.init(ctx, sp, sig)``.  The cycle's record
(``rollout.Trajectory``) is made from the new states and the signals.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core.world import Geometry, RolloutSpec, Scenario, Scene


class Kinematics(NamedTuple):
    """Position-level quantities of one state q.

    Attributes:
      M: (7, 7) joint-space inertia, armature included [kg m²].
      J1: (6, 7) TCP Jacobian, rows (v_x, v_y, v_z, ω_x, ω_y, ω_z), world frame.
      g: (7,) gravity torque: M q̈ + C q̇ + g = τ + τ_e [N m].
      p: (3,) TCP position, world [m].
      R: (3, 3) TCP orientation, columns = TCP axes in world.
      B: (7,) viscous joint damping of the model [N m s/rad] (passive torque −B q̇).
      frames_p: (8, 3), frames_R: (8, 3, 3) world frames of link1..link7 and the probe.
    """

    M: jax.Array
    J1: jax.Array
    g: jax.Array
    p: jax.Array
    R: jax.Array
    B: jax.Array
    frames_p: jax.Array
    frames_R: jax.Array


class Decoupled(NamedTuple):
    """Decoupled task quantities of one state (Ott 2015; paper §III-B).

    Attributes:
      kin: the Kinematics at q.
      Z2: (1, 7) null-space base of J1.
      Z1: (6, 7) = (J1 M⁻¹ J1ᵀ)⁻¹ J1 M⁻¹.
      Jbar2: (1, 7) = (Z2 M Z2ᵀ)⁻¹ Z2 M.
      Jbar: (7, 7) = [J1; J̄2].  Jbar_inv: (7, 7) = [Z1ᵀ Z2ᵀ].
      Jbar_dot: (7, 7) time derivative of J̄ along q̇.
      Lam: (7, 7) = J̄⁻ᵀ M J̄⁻¹ = diag(Λ1, Λ2).
      mu: (7, 7) = (J̄⁻ᵀ C − Λ J̄̇) J̄⁻¹.
      C: (7, 7) Christoffel Coriolis matrix.
      v: (7,) = J̄ q̇ = [v1 (6); v2 (1)].
      M_chol: (7, 7) lower Cholesky factor of M (``linalg.cho_solve`` gives M⁻¹ x).
    """

    kin: Kinematics
    Z2: jax.Array
    Z1: jax.Array
    Jbar2: jax.Array
    Jbar: jax.Array
    Jbar_inv: jax.Array
    Jbar_dot: jax.Array
    Lam: jax.Array
    mu: jax.Array
    C: jax.Array
    v: jax.Array
    M_chol: jax.Array


class HandLink(NamedTuple):
    """A hand's nearest link: surface distance [m] (negative when penetrating), the link's chain index,
    the point on its surface nearest the hand (3,), the unit normal from the link to the hand (3,)."""

    dist: jax.Array
    link: jax.Array
    point: jax.Array
    normal: jax.Array


class Humans(NamedTuple):
    """The humans' stage outputs of one cycle.

    Attributes:
      patient_p: (3,) the patient frame's origin [m] (to which the scan path is attached).  neck_q: (3,) the
        neck's displacement and neck_v: (3,) its rate, in the patient frame [m, m/s], with which ``physics.advance``
        moves the neck (a mocap body) and its tissue.  neck_origin: (3,) where the neck is, world [m] (the patient frame's origin
        moved by the neck's displacement: what the camera sees the probe on).
      hands: ((3,), (3,)) left and right hand centres [m].
      hand_links: (HandLink, HandLink) of the two hands.
      f_probe: (3,) force on the probe at the TCP [N], of which f_push (3,) is the patient's push (the rest is
        the doctor's grasp).  xfrc: (6,) the same as a wrench at the probe's centre of mass (MuJoCo's
        xfrc_applied).  tau_link: (7,) joint torque of the link contacts [N m].
      f_grasp: () hand–probe coupling force [N].  f_link: () doctor–link contact force [N].
      side: () ±1, the sign of Δ that turns joint 1 away from the nearer hand (``avoid_side``).
      f_patient: () [N] the force the patient's motion alone would put on the neck under a perfectly compliant
        arm (``compliant_probe``, along the contact's normal; 0 while the probe is off the neck).
      n_neck: (3,) unit, world: the contact's normal, the direction of the probe's force on the neck in the last
        step (the probe axis while it scans, sideways when a turning neck meets the probe's flank), kept between
        contacts; the neck's force is split into shares along it (``rollout.neck_force_causes``).
    """

    patient_p: jax.Array
    neck_q: jax.Array
    neck_v: jax.Array
    neck_origin: jax.Array
    hands: tuple
    hand_links: tuple
    f_probe: jax.Array
    f_push: jax.Array
    xfrc: jax.Array
    tau_link: jax.Array
    f_grasp: jax.Array
    f_link: jax.Array
    side: jax.Array
    f_patient: jax.Array
    n_neck: jax.Array


class Sensed(NamedTuple):
    """One cycle's measurements.

    Attributes:
      f_E: (3,) filtered probe force in {E} [N].  f_rate: () ᴱḟ_z, the filtered derivative of f_E[2] [N/s].  F_1e: (6,) the external wrench at the TCP, world frame
        (``tcp_wrench``), through the same first-order lag as the observer's τ̂_e (a_n compares the two).
      f_z_true: () the unfiltered, noise-free ᴱf_z [N] (the sensor's: the patient's and the doctor's forces on the
        probe and its inertia are in it).  f_neck: () the magnitude of the probe–neck contact force, normal and
        friction [N]: what the patient's neck feels (``neck_force``); f_neck_axial: () its component along the
        probe axis z_E, > 0 pressing [N].  dropout: () bool, the contact came back after 1–2 cycles off
        (``sensing.contact_gap``).  f_neck_step, f_z_step: () [N] the one-cycle change of f_neck and of f_z_true.
      tau_e: (7,) external torque the controller sees (observer or ideal) [N m].  tau_e_true: (7,) the simulator's.
      d_h, d_b: () camera distances hand–probe and hand–arm [m].  d_p: (3,) probe in the neck frame [m].
      qd_f: (7,) the low-pass filtered joint velocity [rad/s] (``controller.velocity_filter``).
    """

    f_E: jax.Array
    f_rate: jax.Array
    F_1e: jax.Array
    f_z_true: jax.Array
    f_neck: jax.Array
    f_neck_axial: jax.Array
    dropout: jax.Array
    f_neck_step: jax.Array
    f_z_step: jax.Array
    tau_e: jax.Array
    tau_e_true: jax.Array
    d_h: jax.Array
    d_b: jax.Array
    d_p: jax.Array
    qd_f: jax.Array


class Factors(NamedTuple):
    """The five weighting factors, each in [0, 1]."""

    a_h: jax.Array
    a_p: jax.Array
    a_f: jax.Array
    a_n: jax.Array
    a_b: jax.Array


class Desired(NamedTuple):
    """Desired values of the two tasks.

    Attributes:
      p: (3,) TCP position [m].  R: (3, 3) TCP orientation.
      v: (6,) desired twist ẋ1d [m/s, rad/s].  a: (6,) desired acceleration ẍ1d [m/s², rad/s²].
      q1: () joint-1 set-point x2d [rad].
    """

    p: jax.Array
    R: jax.Array
    v: jax.Array
    a: jax.Array
    q1: jax.Array


class TorqueInfo(NamedTuple):
    """What the law computed: its raw command and the terms the tank and the record need.

    Attributes:
      tau_cmd: (7,) the law's raw command [N m] (the robot interface rate-limits and saturates it: ``robot``).
      x1_err: (6,) x̃1.  x2_err: () x̃2.
      tau_ff: (7,) the feed-forward part of τ_cmd: τ_d (or C q̇ under ``kinematic_null``) and
        J1ᵀ(Λ1 ẍ1d + μ11 ẋ1d + D1 ẋ1d).
      tau_cp: (7,) J2ᵀ f2 + τ_lim − τ2, the torque that would turn the strictly projected null-space torque into
        the passive, unprojected J2ᵀ f2 + τ_lim (f2 = −K2 x̃2 − D2 q̇1, τ_lim the joint-limit torque); not part of
        τ_cmd (``gated``).
      tau_spring: (7,) the spring torques of the passive reference, J1ᵀ(−K1 x̃1) − e1 K2 x̃2 − k_lim e (tank.py).
      tau_damp: (7,) its damping torques, J1ᵀ(−D1 ẋ1,f) − e1 D2 q̇1,f − d_lim (|e|/m) q̇_f (the joint-limit zone's
        damping included): passive reference = g + B q̇_f + tau_spring + tau_damp (− τ̂_e when cancelled).
      tau_D1: (7,) the main-task damping torque J1ᵀ(−D1 ẋ1,f) as applied (its rate bounded: ``controller``).
      V_lim: () the joint-limit potential [J] (0 without q).
    """

    tau_cmd: jax.Array
    x1_err: jax.Array
    x2_err: jax.Array
    tau_ff: jax.Array
    tau_cp: jax.Array
    tau_spring: jax.Array
    tau_damp: jax.Array
    tau_D1: jax.Array
    V_lim: jax.Array


class Sent(NamedTuple):
    """tau: (7,) on the motors, gravity included [N m]; raw_rate: (7,) |Δτ_d,raw| / dt, the rate of the law's
    command without gravity [N m/s]; saturation: () largest excess of the command over a torque limit [N m] (0 when
    none saturates); jump: () the largest change of the user command sent since the last cycle (the torque without
    gravity, which the limiter bounds), max |τ_d,k − τ_d,k−1| [N m]."""

    tau: jax.Array
    raw_rate: jax.Array
    saturation: jax.Array
    jump: jax.Array
    misses: jax.Array  # () int32 consecutive cycles whose command was lost, this one included (0: it arrived)


class Faults(NamedTuple):
    """One cycle's faults (``sim/faults``): ft_dropout () bool the F/T driver delivers no new reading, ft_zero ()
    bool it then reads zero (else the last one), ft_bias (6,) added to the F/T reading [N, N m] (drift and
    spikes), ft_spike () bool a spike this cycle; cmd_lost () bool the torque command does not reach the robot;
    cam_loss () bool no camera frame is sampled, cam_late () bool a frame sampled now comes faults.cam_late_extra
    late, cam_ghost () bool a hand is reported near the probe; tau_offset
    (7,) added to the joint torques the observer reads [N m]."""

    ft_dropout: jax.Array
    ft_zero: jax.Array
    ft_bias: jax.Array
    ft_spike: jax.Array
    cmd_lost: jax.Array
    cam_loss: jax.Array
    cam_late: jax.Array
    cam_ghost: jax.Array
    tau_offset: jax.Array


class Books(NamedTuple):
    """One cycle's energy books [J]: V_c the controller's storage (springs, joint-limit potential, the tank
    when on), H = ½ q̇ᵀ M q̇ + V_c the closed loop's, W_c the law's work before this cycle; the two passivity
    measures at this cycle, passivity = V_c − V_c(0) + W_c and passivity_loop = H − H(0) − E_port (the port's
    energy before this cycle); sampling, the sampled springs' exact net energy so far S = Σ (R_k − c W⁺_k − cap_k)
    (``tank.settle``); residual = passivity − sampling, what no booked flow explains; and tol, the running bound of
    the float rounding the residual carries."""

    V_c: jax.Array
    H: jax.Array
    W_c: jax.Array
    passivity: jax.Array
    passivity_loop: jax.Array
    sampling: jax.Array
    residual: jax.Array
    tol: jax.Array


@dataclasses.dataclass(frozen=True)
class Context:
    """The static part of a rollout the stages read: the controller's (nominal) scene, the geometry, the spec,
    and q_lo, q_hi (7,) the joint range [rad], tau_max (7,) the torque limits [N m], patient_R (3, 3) the
    patient frame's orientation."""

    scene: Scene
    geo: Geometry
    rs: RolloutSpec
    q_lo: jax.Array
    q_hi: jax.Array
    tau_max: jax.Array
    patient_R: jax.Array

    @property
    def dt(self) -> float:
        """[s] the control period."""
        return self.rs.dt

    @classmethod
    def make(cls, scene: Scene, geo: Geometry, rs: RolloutSpec) -> Context:
        q_lo, q_hi = (jnp.asarray(x) for x in scene.mj.jnt_range[:7].T)
        return cls(scene=scene, geo=geo, rs=rs, q_lo=q_lo, q_hi=q_hi, tau_max=jnp.asarray(scene.tau_max),
                   patient_R=jnp.asarray(geo.patient_R, float))


class Signals(NamedTuple):
    """One cycle's signals, in the order the stages write them (``None`` until written).

    Attributes:
      k: () int32 the cycle.  t: () [s] its time.  key: the rollout's sensor-noise key.
      sc: the rollout's scenario (the scan path at its depth).  model: the simulated world (``physics.SimModel``: the mjx.Model
        with the rollout's variation and its neck's tissue).
      d: the simulator's data at the cycle's start (``physics.read``).  q, qd: (7,) the arm's joint state
        [rad, rad/s].  dec: the decoupled dynamics at (q, q̇).  fault: the cycle's faults (``faults``).
      hum: the humans (``humans``).  y: the measurements (``sensing``).  fa: the five factors (``factors``).
      mode: () int32 the mode of Algorithm 1, des: the desired values as the modes ask for them, mode_changed:
        () bool, the mode changed in this cycle (``modes``); des then as the tank applies them (``tank.apply``).
      K1_target: (6,), K2_target: () the stiffness schedules' targets (``stiffness``).
      K1: (6,), K2: () the stiffness applied, x1_err: (6,) x̃1 to the applied set-point (``tank.apply``).
      info: the law's terms (``controller``).
      tau_raw: (7,) the law's command after the tank's injection gate (``tank.inject``).
      sent: what the robot interface sends (``robot``).  d_next: the simulator's data after the step,
        mocap_pos: (nmocap, 3) the mocap positions applied, overflow: () int32 MuJoCo Warp's overflow bitmask of
        the step (0: nothing skipped; always 0 on JAX) (``physics.step``).
      books: the energy books of the cycle (``tank.settle``).
    """

    k: jax.Array
    t: jax.Array
    key: jax.Array
    sc: Scenario
    model: Any
    d: Any = None
    q: jax.Array | None = None
    qd: jax.Array | None = None
    dec: Decoupled | None = None
    fault: Faults | None = None
    hum: Humans | None = None
    y: Sensed | None = None
    fa: Factors | None = None
    mode: jax.Array | None = None
    des: Desired | None = None
    mode_changed: jax.Array | None = None
    K1_target: jax.Array | None = None
    K2_target: jax.Array | None = None
    K1: jax.Array | None = None
    K2: jax.Array | None = None
    x1_err: jax.Array | None = None
    info: TorqueInfo | None = None
    tau_raw: jax.Array | None = None
    sent: Sent | None = None
    d_next: Any = None
    mocap_pos: jax.Array | None = None
    overflow: jax.Array | None = None
    books: Books | None = None
