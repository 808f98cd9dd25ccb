"""The closed loop: one control cycle as a pipeline of stages and a rollout of all cycles.

    physics.read → faults → humans → sensing → factors → modes → stiffness → tank.apply → controller
    → tank.inject → robot → physics.step → sensing.observe → tank.settle → record

Every stage has one signature, ``state, sig = stage.step(ctx, state, sp, sig)`` (``signals``): its own state
(``None`` for the stateless factors, stiffness and controller), the StudyParams, and the Signals record of what
the stages before it computed in this cycle.  ``CYCLE`` lists them; ``initial`` is their ``init``s in the same
order, and the cycle's ``Trajectory`` record is made from the new states and the signals.  ``record.scan`` runs
the cycles and folds the records into windows of ``stride`` cycles.

Timing of one cycle k (t = k dt): the arm state (q, q̇) is read from the simulator; the F/T reading and the
neck's force are those of the step just taken (one cycle old, as on a real 1 kHz loop);
the torque computed now is applied during the next step.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core import linalg, record
from hicjax.core.record import Count, Last, Least, Mean, Peak, Sum
from hicjax.core.signals import Context, Signals
from hicjax.core.world import Geometry, ModelVariation, RolloutSpec, Scenario, Scene
from hicjax.sim import faults, humans, physics, scenario, sensing
from hicjax.sim.scene import mjx
from hicjax.control import controller as ctl, factors, modes, robot, stiffness, tank

CONFOUND_S = 0.5  # [s] cycles this close to the doctor's grasp (reach, hold, leave) are not null-space events
LEAK_STIFF = (0.25, 0.5)  # the static yield's weight in the leak ramps from 0 to 1 as an axis's K1 rises over these shares of K1g


class StudyParams(NamedTuple):
    """Every traced parameter of a rollout, as one pytree; a continuous config field ``section.name`` is the
    leaf at the same path (``plan.study_params`` builds it)."""

    controller: ctl.ControllerParams
    factors: factors.FactorParams
    thresholds: factors.Thresholds
    modes: modes.ModeParams
    tank: tank.TankParams
    sensing: sensing.SensingParams
    faults: faults.FaultParams
    robot: robot.RobotParams
    paper_law: jax.Array  # () 1: the printed stiffness law (modes.stiffness_law)
    hard_switch: jax.Array  # () 1: thresholded factors in the stiffness schedule (modes.switching)
    an_compliance: jax.Array  # () 1: K2 drops with a_n (modes.an_compliance)
    design_force: jax.Array  # () [N] the scan path lies at the design depth for this force (stiffness.design_depth,
    #                           from the rollout's own gains); 0: at scenario.path_depth as sampled
    per_mode: stiffness.PerMode  # fixed impedances per mode (modes.stiffness_law = per_mode)


class Carry(NamedTuple):
    """The stages' states, carried from cycle to cycle (the stateless stages have none)."""

    d: mjx.Data
    faults: faults.Schedule
    humans: humans.HumansState
    sensing: sensing.SensingState
    mode: modes.ModeState
    tank: tank.TankState
    controller: ctl.ControllerState
    robot: robot.RobotState


# The cycle: (stage, the Carry field of its state or None); each is called as state, sig = stage(ctx, state, sp, sig)
CYCLE = ((physics.read, "d"), (faults.step, "faults"), (humans.step, "humans"), (sensing.step, "sensing"),
         (factors.step, None), (modes.step, "mode"), (stiffness.step, None), (tank.apply, "tank"), (ctl.step, "controller"),
         (tank.inject, "tank"), (robot.step, "robot"), (physics.step, "d"), (sensing.observe, "sensing"),
         (tank.settle, "tank"))
# The stages' inits in the same order: state, sig = init(ctx, sp, sig)
INIT = ((physics.init, "d"), (faults.init, "faults"), (humans.init, "humans"), (sensing.init, "sensing"),
        (factors.init, None), (modes.init, "mode"), (stiffness.init, None), (tank.init, "tank"), (ctl.init, "controller"),
        (robot.init, "robot"))


class Trajectory(NamedTuple):
    """One record per window of ``stride`` cycles (``record.scan``): ``Last`` fields hold the window's last
    cycle, ``Peak`` its maximum, ``Least`` its minimum, ``Count`` and ``Sum`` its sum, ``Mean`` its mean.
    Shapes (T,) or (T, n).  The fields after ``mocap_pos`` fold every cycle's value of a masked quantity (−inf or
    inf where the mask is off), so the metrics read from them are the same for any stride (``metrics``)."""

    t: Last  # [s]
    mode: Last  # int32
    a: Last  # (T, 5) a_h, a_p, a_f, a_n, a_b
    K1: Last  # (T, 6) applied main-task stiffness
    K2: Last  # (T,)
    x1_err: Last  # (T, 6)
    x2_err: Last  # (T,)
    p: Last  # (T, 3) TCP position
    p_d: Last  # (T, 3) desired TCP position
    f_z: Last  # (T,) ᴱf_z as measured [N]
    f_contact: Last  # (T,) the F/T reading along the probe axis without noise or filter, true ᴱf_z [N]
    t_p: Last  # (T,) task progress [s]
    tank: Last  # (T,) tank energy [J]
    H: Last  # (T,) closed-loop storage ½ q̇ᵀMq̇ + V_c [J]
    E_port: Last  # (T,) energy supplied through the ports [J]
    V_c: Last  # (T,) the controller's storage: the springs, the joint-limit potential (+ tank when on) [J]
    W_c: Last  # (T,) work the law has delivered to the arm before this cycle [J]
    tau: Last  # (T, 7)
    q1: Last  # (T,)
    f_z_peak: Peak  # (T,) max ᴱf_z (true) in the window
    tau_rate_peak: Peak  # (T,) max |τ̇_d| of the user command sent (without gravity) [N m/s]
    tau_jump_peak: Peak  # (T,) max |τ_d,k − τ_d,k−1| over the cycles with a mode change [N m]
    link_force_peak: Peak  # (T,) max doctor–link force [N]
    clearance: Least  # (T,) least true distance of the doctor's hands to the arm's links [m]
    leak: Peak  # (T,) ‖p̃ − F1,pos / K1,pos‖: the TCP error beyond the main task's compliant yield to the true
    #             external wrench's main-task part F1 = Z1 τ_e (its static displacement) where the axis is stiff (leak) [m]
    grasp_force: Mean  # (T,) hand–probe coupling force [N]
    over_limit_cycles: Count  # (T,) cycles with f_contact above the force limit
    sat_cycles: Count  # (T,) cycles with a saturated joint torque
    transitions: Count  # (T,) mode changes in the window
    raw_rate_peak: Peak  # (T, 7) max |Δτ_d,raw| / dt of the law's own command without gravity, per joint [N m/s]
    would_stop_cycles: Count  # (T,) cycles at which a real Panda would stop, for any of STOP_CAUSES
    q_excursion_peak: Peak  # (T,) largest excursion of a joint beyond its range [rad]
    tau_n_peak: Peak  # (T,) max ‖τ̂_e − J1ᵀ F_1e‖, the null-space torque a_n sees [N m]
    nonfinite: Peak  # (T,) bool: NaN/inf in the state
    limit: Peak  # (T,) bool: a joint beyond its range by > 0.01 rad
    qpos: Last  # (T, nq) simulator positions (the arm's) before the window's last step
    mocap_pos: Last  # (T, nmocap, 3) the patient, the neck and the two hands, as applied (for hicjax render)
    mode_cycles: Count  # (T, 6) cycles in each mode (modes.MODE_NAMES order)
    scan_f: Sum  # (T,) Σ measured ᴱf_z over the scanning cycles [N]
    scan_f_sq: Sum  # (T,) Σ (measured ᴱf_z)² over them [N²]
    scan_f_err_sq: Sum  # (T,) Σ (measured ᴱf_z − scenario.target_force)² over them [N²] (centred: no cancellation)
    scan_true_f: Sum  # (T,) Σ true ᴱf_z over them [N]
    scan_track: Sum  # (T,) Σ ‖p − p_d‖ over them [m]
    scan_leak: Sum  # (T,) Σ leak over them [m]
    scan_f_peak: Peak  # (T,) max true ᴱf_z while scanning [N]
    null_cycles: Count  # (T,) cycles of null-space events (avoiding or contacting, no grasp near: metrics)
    doctor_cycles: Count  # (T,) cycles inside the doctor's scheduled approach or touch, no grasp near (tuning)
    doctor_leak: Sum  # (T,) Σ leak over them [m]: a mask that does not move when a parameter moves a mode switch
    null_leak_peak: Peak  # (T,) max leak in them [m]
    null_f_peak: Peak  # (T,) max true ᴱf_z in them [N]
    null_f_least: Least  # (T,) min true ᴱf_z in them [N]
    avoid_clearance: Least  # (T,) least hand–link distance while avoiding [m]
    contact_f_peak: Peak  # (T,) max doctor–link force while contacting [N]
    contact_x2_peak: Peak  # (T,) max x̃2 while contacting [rad]
    contact_x2_least: Least  # (T,) min x̃2 while contacting [rad]
    guide_f: Sum  # (T,) Σ hand–probe force while guiding [N]
    complete_t: Least  # (T,) the time of the cycles at which the scan has reached its end [s]
    stop_t: Least  # (T,) the time of those cycles [s]
    stop_cause_cycles: Count  # (T, 3) cycles of each stop cause (STOP_CAUSES order)
    rate_over_cycles: Count  # (T,) cycles whose sent user command's rate exceeds robot.TAU_RATE_STOP
    dq_ratio_peak: Peak  # (T,) max_j |q̇_j| / robot.dq_max_j
    dq_over_cycles: Count  # (T,) cycles with some |q̇_j| above robot.dq_max_j
    reflex_tau_peak: Peak  # (T,) max_j |τ̂_e,j| / robot.reflex_tau_j
    reflex_tau_cycles: Count  # (T,) cycles with that ratio above 1
    reflex_force_cycles: Count  # (T,) cycles with some |F̂_i| above robot.reflex_force
    f_ext_peak: Peak  # (T,) max ‖F̂‖ of the external force estimated at the TCP from τ̂_e [N]
    f_ext_axis_peak: Peak  # (T,) max_i |F̂_i| of F̂'s base-frame components (what the Cartesian reflex checks) [N]
    nonfinite_t: Least  # (T,) the time of the cycles with a NaN/inf state [s]
    limit_t: Least  # (T,) the time of the cycles with a joint beyond its range by > 0.01 rad [s]
    overflow_t: Least  # (T,) the time of the cycles whose step overflowed a MuJoCo Warp buffer (contacts skipped) [s]
    passivity: Peak  # (T,) V_c − V_c(0) + Σ Δqᵀτ_c, the controller-port measure, every cycle [J]
    passivity_loop: Peak  # (T,) H − H(0) − ∫ q̇ᵀτ_e dt, the closed-loop measure [J]
    tank_least: Least  # (T,) the tank's least energy [J]
    sampling: Peak  # (T,) the sampled springs' exact net energy so far, Σ (R_k − c W⁺_k − cap_k) (tank.settle) [J]
    passivity_residual: Peak  # (T,) passivity − sampling: the energy no booked flow explains [J]
    passivity_over: Peak  # (T,) that residual less the running bound of its float rounding (> 0: not passive) [J]
    books_gap: Peak  # (T,) |residual| less that bound (> 0: a flow, injected or dissipated, that no book holds) [J]
    passivity_tol: Peak  # (T,) the running bound of the residual's float rounding [J]
    neck_f_peak: Peak  # (T,) max magnitude of the probe–neck contact force (normal and friction) [N]
    neck_f_axial_peak: Peak  # (T,) max of its component along the probe axis [N]
    patient_f_peak: Peak  # (T,) max of the patient's share (the force under a perfectly compliant arm) [N]
    contact_cycles: Count  # (T,) cycles with the probe on the neck (its force above sensing.CONTACT_N)
    dropout_cycles: Count  # (T,) cycles at which contact came back after 1–2 cycles off (sensing.contact_gap)
    neck_step_peak: Peak  # (T,) max one-cycle change of the probe–neck force [N]
    ft_step_peak: Peak  # (T,) max one-cycle change of the true ᴱf_z [N]
    neck_over_cycles: Count  # (T, 4) cycles with it above the force limit, by cause (metrics.FORCE_CAUSES)
    reading_over_cycles: Count  # (T,) cycles with the F/T reading above the limit while the neck's force is not
    floor_over_cycles: Count  # (T,) scanning cycles an ideal force-controlled arm would be over the limit:
    #                             ‖target z_E + f_patient n_neck‖, the target along the probe, the patient's share along the normal
    fault_cycles: Count  # (T, 6) cycles with each fault on (FAULT_FLAGS order)
    misses_peak: Peak  # (T,) int32 the longest run of lost torque commands so far in the window


FAULT_FLAGS = ("ft_dropout", "ft_spike", "cmd_lost", "cam_loss", "cam_late", "cam_ghost")  # Trajectory.fault_cycles' columns


STOP_CAUSES = ("rate", "lost", "reflex")  # Trajectory.stop_cause_cycles' columns (metrics: stop_<cause>)


def _stop_causes(raw_rate: jax.Array, sent, reflex_tau: jax.Array, reflex_force: jax.Array) -> jax.Array:
    """(3,) bool, why a real Panda would stop at this cycle (``STOP_CAUSES``): the raw command's rate above
    robot.TAU_RATE_STOP on some joint (raw_rate (7,) [N m/s]; controller_torque_discontinuity); the
    FRANKA_MISSES_STOP-th command in a row lost (communication_constraints_violation); the collision reflex, an
    estimated external joint torque above its threshold (reflex_tau (7,): max_j |τ̂_e,j| / robot.reflex_tau_j > 1)
    or a component of the estimated external force above robot.reflex_force (reflex_force (): max_i |F̂_i| / it
    > 1; cartesian_reflex / joint_reflex)."""
    return jnp.stack([linalg.fold(jnp.logical_or, raw_rate > robot.TAU_RATE_STOP),
                      sent.misses >= faults.FRANKA_MISSES_STOP,
                      (linalg.fold(jnp.maximum, reflex_tau) > 1.0) | (reflex_force > 1.0)])


def _external_force(J1: jax.Array, tau_e: jax.Array) -> jax.Array:
    """F̂ (3,) [N], base frame: the force part of the wrench at the TCP that explains τ_e (7,) best,
    (J1 J1ᵀ + 10⁻⁶ I)⁻¹ J1 τ_e (as the robot estimates its Cartesian external wrench from the joint torques)."""
    L = linalg.cholesky(linalg.mm(J1, J1.T) + 1e-6 * jnp.eye(6, dtype=J1.dtype))
    return linalg.cho_solve(L, linalg.mm(J1, tau_e[:, None]))[:3, 0]


def neck_force_causes(dec, hum: humans.Humans, f_neck: jax.Array, limit: float) -> jax.Array:
    """(4,) bool, one cause of a cycle whose probe–neck force f_neck [N] (its magnitude) exceeds ``limit``: the
    patient, the doctor, the controller or their combination (``metrics.FORCE_CAUSES`` order).  Shares along the
    contact's normal ``hum.n_neck``, the direction of that force: the patient's, the force the patient's motion
    alone would press the neck with under a perfectly compliant arm (its inertia against the tissue:
    ``humans.compliant_probe``); the doctor's, the grasp's push on the probe into the neck and the main-task part
    Z1 τ_link of a push on a link; the controller's, the rest.  A share explains the
    crossing only if it alone exceeds the limit: the controller's first (so that no crossing the law could have
    caused alone is booked to a human), then the larger human share's; a crossing no single share explains is
    "combined" (20.3 N of 19.8 N from the controller and 0.5 N from the patient is nobody's alone)."""
    n = hum.n_neck
    doctor = jnp.maximum(linalg.mm(hum.f_probe - hum.f_push, n) + linalg.mm(linalg.mm(dec.Z1, hum.tau_link)[:3], n),
                         0.0)
    controller = f_neck - hum.f_patient - doctor
    over = f_neck > limit
    ctrl = over & (controller > limit)
    patient = over & ~ctrl & (hum.f_patient > limit) & (hum.f_patient >= doctor)
    doc = over & ~ctrl & ~patient & (doctor > limit)
    return jnp.stack([patient, doc, ctrl, over & ~ctrl & ~patient & ~doc])


def leak(x1_err: jax.Array, F1: jax.Array, K1: jax.Array, K1g: jax.Array) -> jax.Array:
    """() [m]: the TCP error beyond the main task's compliant yield, ‖p̃ − w ⊙ F1,pos / K1,pos‖; x1_err (6,) x̃1
    [m, rad], F1 (6,) the true external wrench's main-task part [N, N m], K1 (6,) the applied stiffness, K1g (6,)
    its goal.  The static yield F/K is subtracted with a weight w that rises linearly from 0 to 1 as an axis's K1
    rises from LEAK_STIFF[0] to LEAK_STIFF[1] × K1g: an axis the schedules have softened (a_f in a sneeze, a_h,
    hard switching's zero) never reaches its static yield (35 N over K ≈ 1 N/m read as 35 m before 2026-12-25), so
    there its whole error counts, bounded by where the TCP really is — and softening an axis cannot hide an
    error from the tuning objective.  Continuous in K1 (its gradient finite at K1 = 0)."""
    lo, hi = LEAK_STIFF
    w = jnp.clip((K1[:3] / K1g[:3] - lo) / (hi - lo), 0.0, 1.0)
    return linalg.safe_norm(x1_err[:3] - w * F1[:3] / jnp.maximum(K1[:3], lo * K1g[:3]))


def _record(ctx: Context, c: Carry, sp: StudyParams, sig: Signals) -> Trajectory:
    """The cycle's record (before windowing) from the new states ``c`` and the cycle's signals."""
    kin, y, info, sent, hum, q, k = sig.dec.kin, sig.y, sig.info, sig.sent, sig.hum, sig.q, sig.k
    F1 = linalg.mm(sig.dec.Z1, y.tau_e_true)  # the true external wrench's main-task part [N, N m]
    lk = leak(info.x1_err, F1, c.tank.K1, sp.controller.K1g)
    raw_rate = jnp.where(k > 0, sent.raw_rate, 0.0)
    excursion = jnp.maximum(jnp.maximum(ctx.q_lo - q, q - ctx.q_hi), 0.0)
    masked = _masked(ctx, c, sp, sig, lk, raw_rate)
    return Trajectory(
        t=sig.t, mode=c.mode.mode, a=jnp.stack(list(sig.fa)), K1=c.tank.K1, K2=c.tank.K2, x1_err=info.x1_err,
        x2_err=info.x2_err, p=kin.p, p_d=sig.des.p, f_z=y.f_E[2], f_contact=y.f_z_true, t_p=c.mode.t_p,
        tank=c.tank.energy, H=sig.books.H, E_port=c.tank.E_port, V_c=sig.books.V_c, W_c=sig.books.W_c, tau=sent.tau,
        q1=q[0], f_z_peak=y.f_z_true, tau_rate_peak=jnp.where(k > 0, sent.jump / ctx.dt, 0.0),
        tau_jump_peak=jnp.where(sig.mode_changed, sent.jump, 0.0), link_force_peak=hum.f_link, leak=lk,
        clearance=linalg.fold(jnp.minimum, jnp.stack([hl.dist for hl in hum.hand_links])),
        grasp_force=hum.f_grasp, over_limit_cycles=(y.f_z_true > ctx.rs.force_limit).astype(jnp.int32),
        sat_cycles=(sent.saturation > 0).astype(jnp.int32), transitions=sig.mode_changed.astype(jnp.int32),
        raw_rate_peak=raw_rate,
        would_stop_cycles=linalg.fold(jnp.logical_or, masked["stop_cause_cycles"] > 0).astype(jnp.int32),
        q_excursion_peak=linalg.fold(jnp.maximum, excursion), tau_n_peak=linalg.safe_norm(y.tau_e - linalg.mm(kin.J1.T, y.F_1e)),
        nonfinite=~linalg.fold(jnp.logical_and, jnp.isfinite(jnp.concatenate([c.d.qpos, c.d.qvel]))),
        limit=linalg.fold(jnp.logical_or, (q < ctx.q_lo - 0.01) | (q > ctx.q_hi + 0.01)), qpos=sig.d.qpos,
        mocap_pos=sig.mocap_pos, **masked)


def _masked(ctx: Context, c: Carry, sp: StudyParams, sig: Signals, leak, raw_rate) -> dict:
    """The record's every-cycle fields (the Trajectory's after ``mocap_pos``)."""
    kin, y, hum, q, t, mode = sig.dec.kin, sig.y, sig.hum, sig.q, sig.t, c.mode.mode
    rp, books = sp.robot, sig.books
    inf = jnp.asarray(jnp.inf, t.dtype)
    where = lambda m, x, empty: jnp.where(m, x, empty)
    scan = mode == modes.SCANNING
    near_grasp = humans.grasp_nearby(sig.sc, t, CONFOUND_S)
    null = ((mode == modes.AVOIDING) | (mode == modes.CONTACTING)) & ~near_grasp
    doctor = (humans.scheduled(sig.sc, "approach", t) | humans.scheduled(sig.sc, "contact", t)) & ~near_grasp
    contacting, f_true = mode == modes.CONTACTING, y.f_z_true
    dq_ratio = linalg.fold(jnp.maximum, jnp.abs(sig.qd) / rp.dq_max)
    reflex_tau = jnp.abs(y.tau_e) / rp.reflex_tau  # (7,)
    reflex = linalg.fold(jnp.maximum, reflex_tau)
    F_ext = _external_force(kin.J1, y.tau_e)  # (3,) once per cycle: its magnitude and its largest component
    F_axis = linalg.fold(jnp.maximum, jnp.abs(F_ext))
    causes = _stop_causes(raw_rate, sig.sent, reflex_tau, F_axis / rp.reflex_force)
    stop = linalg.fold(jnp.logical_or, causes)
    bad_q = linalg.fold(jnp.logical_or, (q < ctx.q_lo - 0.01) | (q > ctx.q_hi + 0.01))
    finite = linalg.fold(jnp.logical_and, jnp.isfinite(jnp.concatenate([c.d.qpos, c.d.qvel])))
    neck_over = neck_force_causes(sig.dec, hum, y.f_neck, ctx.rs.force_limit)
    count = lambda m: m.astype(jnp.int32)
    return dict(
        mode_cycles=count(jnp.arange(6) == mode), scan_f=where(scan, y.f_E[2], 0.0),
        scan_f_sq=where(scan, y.f_E[2] ** 2, 0.0), scan_f_err_sq=where(scan, (y.f_E[2] - sp.per_mode.f_scan) ** 2, 0.0),
        scan_true_f=where(scan, f_true, 0.0),
        scan_track=where(scan, linalg.safe_norm(kin.p - sig.des.p), 0.0), scan_leak=where(scan, leak, 0.0),
        scan_f_peak=where(scan, f_true, -inf), null_cycles=count(null), doctor_cycles=count(doctor),
        doctor_leak=where(doctor, leak, 0.0), null_leak_peak=where(null, leak, -inf),
        null_f_peak=where(null, f_true, -inf), null_f_least=where(null, f_true, inf),
        avoid_clearance=where(mode == modes.AVOIDING, linalg.fold(jnp.minimum, jnp.stack(
            [hl.dist for hl in hum.hand_links])), inf),
        contact_f_peak=where(contacting, hum.f_link, -inf), contact_x2_peak=where(contacting, sig.info.x2_err, -inf),
        contact_x2_least=where(contacting, sig.info.x2_err, inf), guide_f=where(mode == modes.GUIDING, hum.f_grasp, 0.0),
        complete_t=where(c.mode.t_p >= sig.sc.path.T - 0.5 * ctx.dt, t, inf),
        stop_t=where(stop, t, inf), stop_cause_cycles=count(causes), f_ext_peak=linalg.safe_norm(F_ext),
        f_ext_axis_peak=F_axis,
        rate_over_cycles=count((sig.k > 0) & (sig.sent.jump / ctx.dt > robot.TAU_RATE_STOP)),
        dq_ratio_peak=dq_ratio, dq_over_cycles=count(dq_ratio > 1.0), reflex_tau_peak=reflex,
        reflex_tau_cycles=count(reflex > 1.0), reflex_force_cycles=count(F_axis > rp.reflex_force),
        nonfinite_t=where(finite, inf, t), limit_t=where(bad_q, t, inf), overflow_t=where(sig.overflow != 0, t, inf),
        passivity=books.passivity,
        passivity_loop=books.passivity_loop, tank_least=c.tank.energy, sampling=books.sampling,
        passivity_residual=books.residual, passivity_over=books.residual - books.tol,
        books_gap=jnp.abs(books.residual) - books.tol, passivity_tol=books.tol,
        neck_f_peak=y.f_neck, neck_f_axial_peak=y.f_neck_axial, patient_f_peak=hum.f_patient,
        neck_over_cycles=count(neck_over),
        contact_cycles=count(y.f_neck > sensing.CONTACT_N), dropout_cycles=count(y.dropout),
        neck_step_peak=y.f_neck_step, ft_step_peak=y.f_z_step,
        reading_over_cycles=count((f_true > ctx.rs.force_limit) & (y.f_neck <= ctx.rs.force_limit)),
        floor_over_cycles=count((linalg.safe_norm(sp.per_mode.f_scan * kin.R[:, 2] + hum.f_patient * hum.n_neck)
                                 > ctx.rs.force_limit) & scan),
        fault_cycles=count(jnp.stack([getattr(sig.fault, n) for n in FAULT_FLAGS])), misses_peak=sig.sent.misses)


def _signals(k: jax.Array, dt: float, key: jax.Array, sc: Scenario, mx_sim) -> Signals:
    return Signals(k=k, t=k.astype(float) * dt, key=key, sc=sc, model=mx_sim)


def initial(ctx: Context, sp: StudyParams, sc: Scenario, mx_sim, key) -> Carry:
    """The stages' initial states: the arm at home at rest, the humans parked, waiting at the current pose."""
    states, sig = {}, _signals(jnp.int32(0), ctx.dt, key, sc, mx_sim)
    for init, part in INIT:
        states[part], sig = init(ctx, sp, sig)
    return Carry(**{f: states[f] for f in Carry._fields})


def cycle(ctx: Context, c: Carry, sp: StudyParams, sc: Scenario, mx_sim, key, k) -> tuple[Carry, Trajectory]:
    """One control cycle k: every stage of ``CYCLE`` in turn; returns the new states and the cycle's record."""
    states, sig = c._asdict(), _signals(k, ctx.dt, key, sc, mx_sim)
    for stage, part in CYCLE:
        states[part], sig = stage(ctx, states.get(part), sp, sig)
    new = Carry(**{f: states[f] for f in Carry._fields})
    return new, _record(ctx, new, sp, sig)


def make_rollout(scene: Scene, geo: Geometry, rs: RolloutSpec) -> Callable:
    """A pure function (params, scenario, variation, key) -> (Carry, Trajectory) for one rollout.

    ``scene`` is the controller's (nominal) model; the simulated one is it with the ModelVariation applied.
    """
    ctx = Context.make(scene, geo, rs)

    def rollout(sp: StudyParams, sc: Scenario, var: ModelVariation, key):
        depth = stiffness.design_depth(sp.design_force, geo.neck_k, sp.factors, sp.controller.K1g[2], rs.force_limit)
        sc = scenario.at_depth(sc, depth)
        mx_sim = physics.simulated_model(scene, var)
        return record.scan(lambda c, k: cycle(ctx, c, sp, sc, mx_sim, key, k), initial(ctx, sp, sc, mx_sim, key),
                           rs.steps, rs.stride, Trajectory, remat=rs.remat, grad_window=rs.grad_window,
                           fold=rs.fold)

    return rollout
