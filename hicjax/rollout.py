"""The closed loop: one control cycle as a pipeline of stages and a rollout of all cycles.

    humans → sensing → factors → modes → tank → controller → robot interface → physics → (observer) → record

Each stage is a module with its own state and ``step`` (``humans``, ``sensing``, ``factors`` (stateless),
``modes``, ``tank``, ``controller`` (stateless), ``robot``, ``physics``); ``cycle`` calls them in that order and
``initial`` is their ``init``s.  ``record.scan`` runs the cycles and folds each cycle's ``Trajectory`` record
into windows of ``stride`` cycles.

Timing of one cycle k (t = k dt): the arm state (q, q̇) is read from the simulator; the F/T reading and the
simulator's constraint forces are those of the step just taken (one cycle old, as on a real 1 kHz loop);
the torque computed now is applied during the next step.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from hicjax import controller as ctl
from hicjax import dynamics, factors, humans, linalg, modes, physics, record, robot, scenario, sensing, tank
from hicjax.record import Count, Last, Least, Mean, Peak
from hicjax.scenario import Geometry, ModelVariation, Scenario
from hicjax.scene import Scene, mjx


@dataclasses.dataclass(frozen=True)
class RolloutSpec:
    """The static part of a rollout (fixes shapes and code paths); ``plan.rollout_spec`` makes it."""

    steps: int
    stride: int
    dt: float  # [s] control period = the scene's timestep
    camera_period: int  # cycles
    camera_latency: float  # [s]
    ideal_tau_e: bool
    force_limit: float  # [N]
    inertia_damping: bool = False  # controller.damping is "lambda": the law computes Λ1^½
    remat: bool = False  # jax.checkpoint each cycle (reverse-mode gradients: memory of one carry per cycle)
    grad_window: int = 0  # > 0: truncated backpropagation, the carry's gradient is cut every this many cycles


class StudyParams(NamedTuple):
    """Every traced parameter of a rollout, as one pytree; a continuous config field ``section.name`` is the
    leaf at the same path (``plan.study_params`` builds it)."""

    controller: ctl.ControllerParams
    factors: factors.FactorParams
    thresholds: factors.Thresholds
    modes: modes.ModeParams
    tank: tank.TankParams
    sensing: sensing.SensingParams
    robot: robot.RobotParams
    paper_law: jax.Array  # () 1: the printed stiffness law (modes.stiffness_law)
    hard_switch: jax.Array  # () 1: thresholded factors in the stiffness schedule (modes.switching)
    an_compliance: jax.Array  # () 1: K2 drops with a_n (modes.an_compliance)
    design_force: jax.Array  # () [N] the scan path lies at the design depth for this force (scenario.design_depth,
    #                           from the rollout's own gains); 0: at scenario.path_depth as sampled
    per_mode: factors.PerMode  # fixed impedances per mode (modes.stiffness_law = per_mode)


class Carry(NamedTuple):
    d: mjx.Data
    humans: humans.HumansState
    sensing: sensing.SensingState
    mode: modes.ModeState
    tank: tank.TankState
    robot: robot.RobotState
    E_port: jax.Array  # () ∫ q̇ᵀ τ_e dt so far [J]
    W_c: jax.Array  # () work the law has delivered to the arm so far, Σ Δqᵀ τ_c [J] (tank.py)


class Trajectory(NamedTuple):
    """One record per window of ``stride`` cycles (``record.scan``): ``Last`` fields hold the window's last
    cycle, ``Peak`` its maximum, ``Count`` its sum, ``Mean`` its mean.  Shapes (T,) or (T, n)."""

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
    f_contact: Last  # (T,) true probe–neck normal force proxy: ᴱf_z without noise [N]
    t_p: Last  # (T,) task progress [s]
    tank: Last  # (T,) tank energy [J]
    H: Last  # (T,) closed-loop storage ½ q̇ᵀMq̇ + V_c [J]
    E_port: Last  # (T,) energy supplied through the ports [J]
    V_c: Last  # (T,) the controller's storage: the springs, the joint-limit potential (+ tank when on) [J]
    W_c: Last  # (T,) work the law has delivered to the arm before this cycle [J]
    tau: Last  # (T, 7)
    q1: Last  # (T,)
    f_z_peak: Peak  # (T,) max ᴱf_z (true) in the window
    tau_rate_peak: Peak  # (T,) max |τ̇| [N m/s]
    tau_jump_peak: Peak  # (T,) max |τ_k − τ_k−1| over the cycles with a mode change [N m]
    link_force_peak: Peak  # (T,) max doctor–link force [N]
    clearance: Least  # (T,) least true distance of the doctor's hands to the arm's links [m]
    leak: Peak  # (T,) ‖p̃ − F1,pos / K1,pos‖: the TCP error beyond the main task's compliant yield to the true
    #             external wrench's main-task part F1 = Z1 τ_e (its static displacement) [m]
    grasp_force: Mean  # (T,) hand–probe coupling force [N]
    over_limit_cycles: Count  # (T,) cycles with f_contact above the force limit
    sat_cycles: Count  # (T,) cycles with a saturated joint torque
    transitions: Count  # (T,) mode changes in the window
    raw_rate_peak: Peak  # (T, 7) max |τ_raw(k) − τ_raw(k−1)| / dt of the law's own command, per joint [N m/s]
    would_stop_cycles: Count  # (T,) cycles whose raw command rate exceeds robot.TAU_RATE_STOP on some joint
    dq_peak: Peak  # (T, 7) max |q̇| per joint [rad/s]
    q_excursion_peak: Peak  # (T,) largest excursion of a joint beyond its range [rad]
    tau_e_peak: Peak  # (T, 7) max |τ̂_e| per joint, the estimate the controller sees [N m]
    f_ext_peak: Peak  # (T,) max ‖F̂‖ of the external force estimated at the TCP from τ̂_e [N]
    nonfinite: Peak  # (T,) bool: NaN/inf in the state
    limit: Peak  # (T,) bool: a joint beyond its range by > 0.01 rad
    qpos: Last  # (T, nq) simulator positions (arm, neck tissue) before the window's last step
    mocap_pos: Last  # (T, nmocap, 3) patient base and the two hands, as applied (for hicjax render)


def _external_force(J1: jax.Array, tau_e: jax.Array) -> jax.Array:
    """‖F̂‖ [N]: the force part of the wrench at the TCP that explains τ_e (7,) best, (J1 J1ᵀ + 10⁻⁶ I)⁻¹ J1 τ_e
    (as the robot estimates its Cartesian external wrench from the joint torques)."""
    L = linalg.cholesky(linalg.mm(J1, J1.T) + 1e-6 * jnp.eye(6, dtype=J1.dtype))
    return linalg.safe_norm(linalg.cho_solve(L, linalg.mm(J1, tau_e[:, None]))[:3, 0])


def _record(rs: RolloutSpec, k, t, c: Carry, new: Carry, fa, des, info, sent: robot.Sent, y: sensing.Sensed,
            hum: humans.Humans, dec, qd, q_lo, q_hi, V_c, H, mocap_pos) -> Trajectory:
    """The cycle's record (before windowing)."""
    kin = dec.kin
    q = c.d.qpos[:7]
    F1 = linalg.mm(dec.Z1, y.tau_e_true)  # the true external wrench's main-task part [N, N m]
    leak = linalg.safe_norm(info.x1_err[:3] - F1[:3] / jnp.maximum(new.tank.K1[:3], 1.0))
    tau_jump = linalg.fold(jnp.maximum, jnp.abs(sent.tau - c.robot.tau))  # [N m] in one cycle
    changed = (new.mode.mode != c.mode.mode) & (k > 0)
    raw_rate = jnp.where(k > 0, sent.raw_rate, 0.0)
    return Trajectory(
        t=t, mode=new.mode.mode, a=jnp.stack(list(fa)), K1=new.tank.K1, K2=new.tank.K2, x1_err=info.x1_err,
        x2_err=info.x2_err, p=kin.p, p_d=des.p, f_z=y.f_E[2], f_contact=y.f_z_true, t_p=new.mode.t_p,
        tank=new.tank.energy, H=H, E_port=new.E_port, V_c=V_c, W_c=c.W_c, tau=sent.tau, q1=q[0], f_z_peak=y.f_z_true,
        tau_rate_peak=jnp.where(k > 0, tau_jump / rs.dt, 0.0), tau_jump_peak=jnp.where(changed, tau_jump, 0.0),
        link_force_peak=hum.f_link, leak=leak,
        clearance=linalg.fold(jnp.minimum, jnp.stack([hl.dist for hl in hum.hand_links])),
        grasp_force=hum.f_grasp,
        over_limit_cycles=(y.f_z_true > rs.force_limit).astype(jnp.int32),
        sat_cycles=(sent.saturation > 0).astype(jnp.int32), transitions=changed.astype(jnp.int32),
        raw_rate_peak=raw_rate,
        would_stop_cycles=linalg.fold(jnp.logical_or, raw_rate > robot.TAU_RATE_STOP).astype(jnp.int32),
        dq_peak=jnp.abs(qd), q_excursion_peak=linalg.fold(jnp.maximum, jnp.maximum(jnp.maximum(q_lo - q, q - q_hi), 0.0)),
        tau_e_peak=jnp.abs(y.tau_e), f_ext_peak=_external_force(kin.J1, y.tau_e),
        nonfinite=~linalg.fold(jnp.logical_and, jnp.isfinite(jnp.concatenate([new.d.qpos, new.d.qvel]))),
        limit=linalg.fold(jnp.logical_or, (q < q_lo - 0.01) | (q > q_hi + 0.01)), qpos=c.d.qpos, mocap_pos=mocap_pos)


def initial(scene: Scene, geo: Geometry, sp: StudyParams) -> Carry:
    """The stages' initial states: the arm at home at rest, the humans parked, waiting at the current pose."""
    d = physics.init(scene, geo)
    q, qd = d.qpos[:7], d.qvel[:7]
    dec = dynamics.decouple(scene, q, qd)
    kin = dec.kin
    hum = humans.parked(geo, kin)
    neck_R = jnp.asarray(geo.patient_R, float)
    truth = sensing.camera_truth(kin, hum, neck_R)
    fa = factors.factors(truth[0], truth[1], truth[2:], jnp.asarray(0.0, float), jnp.zeros(7), kin.J1,
                         jnp.zeros(6), sp.factors)
    K1, K2 = factors.stiffness(fa, sp.controller.K1g, sp.controller.K2g, sp.paper_law)
    return Carry(d=d, humans=humans.init(), sensing=sensing.init(dec, qd, hum, neck_R),
                 mode=modes.init_state(kin.p, kin.R, q[0]), tank=tank.init(sp.tank, K1, K2, kin.p, kin.R, q[0]),
                 robot=robot.init(kin.g), E_port=jnp.zeros(()), W_c=jnp.zeros(()))


def make_rollout(scene: Scene, geo: Geometry, rs: RolloutSpec) -> Callable:
    """A pure function (params, scenario, variation, key) -> (Carry, Trajectory) for one rollout.

    ``scene`` is the controller's (nominal) model; the simulated one is it with the ModelVariation applied.
    """
    dt = rs.dt
    q_lo, q_hi = (jnp.asarray(x) for x in scene.mj.jnt_range[:7].T)
    tau_max = jnp.asarray(scene.tau_max)
    neck_R = jnp.asarray(geo.patient_R, float)

    def cycle(c: Carry, sp: StudyParams, sc: Scenario, mx_sim, key, k):
        t = k.astype(float) * dt
        q, qd = c.d.qpos[:7], c.d.qvel[:7]
        dec = dynamics.decouple(scene, q, qd)
        kin = dec.kin
        hs, hum = humans.step(c.humans, sc, geo, t, kin, qd)
        ss, y = sensing.step(c.sensing, sp.sensing, scene, c.d, kin, hum, neck_R, k, t, key,
                             qd_tau=sp.controller.velocity_filter, dt=dt,
                             ideal_tau_e=rs.ideal_tau_e, camera_period=rs.camera_period,
                             camera_latency=rs.camera_latency)
        fa = factors.factors(y.d_h, y.d_b, y.d_p, y.f_E[2], y.tau_e, kin.J1, y.F_1e, sp.factors)
        ms, des = modes.step(c.mode, fa, sp.thresholds, sp.modes, sc.path, p=kin.p, R=kin.R, q1=q[0],
                             neck_p=hum.neck_p, neck_R=neck_R, t=t, side=humans.avoid_side(kin, hum.hands), dt=dt)
        K1_t, K2_t = factors.stiffness(factors.scheduled(fa, sp.thresholds, sp.hard_switch), sp.controller.K1g,
                                       sp.controller.K2g, sp.paper_law, sp.an_compliance)
        K1_m, K2_m = factors.mode_stiffness(ms.mode, sp.per_mode, sp.controller.K1g, sp.controller.K2g)
        w = sp.per_mode.weight
        K1_t = factors.filtered((1 - w) * K1_t + w * K1_m, c.tank.K1, sp.controller.stiffness_filter,
                                sp.controller.stiffness_rise, dt)
        K2_t = factors.filtered((1 - w) * K2_t + w * K2_m, c.tank.K2, sp.controller.stiffness_filter,
                                sp.controller.stiffness_rise, dt)
        ts, des, x1_err = tank.schedule(c.tank, sp.tank, K1_t, K2_t, des, kin.p, kin.R, q[0], dt)
        info = ctl.torque(dec, qd, q[0], des, ts.K1, ts.K2, sp.controller, tau_max=tau_max, tau_e=y.tau_e,
                          x1_err=x1_err, qd_damping=y.qd_f, inertia_damping=rs.inertia_damping, q=q,
                          q_range=(q_lo, q_hi))
        g_c = tank.inject_gate(ts, sp.tank, tank.injection_bound(dec, qd, info, y.tau_e, dt), dt)
        ts = ts._replace(g_c=g_c)
        rb, sent = robot.step(c.robot, ctl.gated(info, g_c), sp.robot, tau_max, dt)
        d, mocap_pos = physics.step(scene, geo, mx_sim, c.d, sent.tau, hum)
        ss = sensing.observe(ss, dec, qd, sent.tau, dt)

        V_c = tank.storage(ts.K1, info.x1_err, ts.K2, info.x2_err, ts.energy, sp.tank.enabled) + info.V_lim
        H = 0.5 * linalg.mm(qd, linalg.mm(kin.M, qd)) + V_c
        dq = d.qpos[:7] - q  # the step's joint displacement: the work of the held torque τ is Δqᵀτ
        ts = tank.settle(ts, sp.tank, linalg.mm(dq, sent.tau - ctl.passive_reference(info)),
                         -linalg.mm(dq, info.tau_damp))
        tau_c = sent.tau - kin.g - sp.controller.friction_comp * kin.B * y.qd_f  # the law beyond its model terms
        new = Carry(d=d, humans=hs, sensing=ss, mode=ms, tank=ts, robot=rb,
                    E_port=c.E_port + dt * linalg.mm(qd, y.tau_e_true), W_c=c.W_c + linalg.mm(dq, tau_c))
        return new, _record(rs, k, t, c, new, fa, des, info, sent, y, hum, dec, qd, q_lo, q_hi, V_c, H, mocap_pos)

    def rollout(sp: StudyParams, sc: Scenario, var: ModelVariation, key):
        sc = scenario.at_depth(sc, scenario.design_depth(sp.design_force, geo.neck_k, sp.factors, sp.controller.K1g[2]))
        mx_sim = physics.simulated_model(scene, var)
        return record.scan(lambda c, k: cycle(c, sp, sc, mx_sim, key, k), initial(scene, geo, sp), rs.steps, rs.stride,
                           Trajectory, remat=rs.remat, grad_window=rs.grad_window)

    return rollout
