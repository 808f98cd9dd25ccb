"""The closed loop: one control cycle as a pipeline of stages and a rollout of all cycles.

    physics.read → humans → sensing → factors → modes → stiffness → tank.apply → controller → tank.inject
    → robot → physics.step → sensing.observe → tank.settle → record

Every stage has one signature, ``state, sig = stage.step(ctx, state, sp, sig)`` (``signals``): its own state
(``None`` for the stateless factors, stiffness and controller), the StudyParams, and the Signals record of what
the stages before it computed in this cycle.  ``CYCLE`` lists them; ``initial`` is their ``init``s in the same
order, and the cycle's ``Trajectory`` record is made from the new states and the signals.  ``record.scan`` runs
the cycles and folds the records into windows of ``stride`` cycles.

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
from hicjax import factors, humans, linalg, modes, physics, record, robot, scenario, sensing, stiffness, tank
from hicjax.record import Count, Last, Least, Mean, Peak
from hicjax.scenario import Geometry, ModelVariation, Scenario
from hicjax.scene import Scene, mjx
from hicjax.signals import Context, Signals


@dataclasses.dataclass(frozen=True)
class RolloutSpec:
    """The static part of a rollout (fixes shapes and code paths); ``plan.rollout_spec`` makes it."""

    steps: int
    stride: int
    dt: float  # [s] control period = the scene's timestep
    camera_period: int  # cycles
    camera_latency: int  # cycles
    ideal_tau_e: bool
    force_limit: float  # [N]
    inertia_damping: bool = False  # controller.damping is "lambda": the law computes Λ1^½
    remat: bool = False  # jax.checkpoint each cycle (reverse-mode gradients: memory of one carry per cycle)
    grad_window: int = 0  # > 0: truncated backpropagation, the carry's gradient is cut every this many cycles
    relax_temperature: float = 0.0  # > 0: the straight-through relaxation of the mode selection (modes.select)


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
    per_mode: stiffness.PerMode  # fixed impedances per mode (modes.stiffness_law = per_mode)


class Carry(NamedTuple):
    """The stages' states, carried from cycle to cycle (the stateless stages have none)."""

    d: mjx.Data
    humans: humans.HumansState
    sensing: sensing.SensingState
    mode: modes.ModeState
    tank: tank.TankState
    robot: robot.RobotState


# The cycle: (stage, the Carry field of its state or None); each is called as state, sig = stage(ctx, state, sp, sig)
CYCLE = ((physics.read, "d"), (humans.step, "humans"), (sensing.step, "sensing"), (factors.step, None),
         (modes.step, "mode"), (stiffness.step, None), (tank.apply, "tank"), (ctl.step, None),
         (tank.inject, "tank"), (robot.step, "robot"), (physics.step, "d"), (sensing.observe, "sensing"),
         (tank.settle, "tank"))
# The stages' inits in the same order: state, sig = init(ctx, sp, sig)
INIT = ((physics.init, "d"), (humans.init, "humans"), (sensing.init, "sensing"), (factors.init, None),
        (modes.init, "mode"), (stiffness.init, None), (tank.init, "tank"), (robot.init, "robot"))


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
    tau_n_peak: Peak  # (T,) max ‖τ̂_e − J1ᵀ F_1e‖, the null-space torque a_n sees [N m]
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


def _record(ctx: Context, c: Carry, sig: Signals) -> Trajectory:
    """The cycle's record (before windowing) from the new states ``c`` and the cycle's signals."""
    kin, y, info, sent, hum, q, k = sig.dec.kin, sig.y, sig.info, sig.sent, sig.hum, sig.q, sig.k
    F1 = linalg.mm(sig.dec.Z1, y.tau_e_true)  # the true external wrench's main-task part [N, N m]
    leak = linalg.safe_norm(info.x1_err[:3] - F1[:3] / jnp.maximum(c.tank.K1[:3], 1.0))
    raw_rate = jnp.where(k > 0, sent.raw_rate, 0.0)
    excursion = jnp.maximum(jnp.maximum(ctx.q_lo - q, q - ctx.q_hi), 0.0)
    return Trajectory(
        t=sig.t, mode=c.mode.mode, a=jnp.stack(list(sig.fa)), K1=c.tank.K1, K2=c.tank.K2, x1_err=info.x1_err,
        x2_err=info.x2_err, p=kin.p, p_d=sig.des.p, f_z=y.f_E[2], f_contact=y.f_z_true, t_p=c.mode.t_p,
        tank=c.tank.energy, H=sig.books.H, E_port=c.tank.E_port, V_c=sig.books.V_c, W_c=sig.books.W_c, tau=sent.tau,
        q1=q[0], f_z_peak=y.f_z_true, tau_rate_peak=jnp.where(k > 0, sent.jump / ctx.dt, 0.0),
        tau_jump_peak=jnp.where(sig.mode_changed, sent.jump, 0.0), link_force_peak=hum.f_link, leak=leak,
        clearance=linalg.fold(jnp.minimum, jnp.stack([hl.dist for hl in hum.hand_links])),
        grasp_force=hum.f_grasp, over_limit_cycles=(y.f_z_true > ctx.rs.force_limit).astype(jnp.int32),
        sat_cycles=(sent.saturation > 0).astype(jnp.int32), transitions=sig.mode_changed.astype(jnp.int32),
        raw_rate_peak=raw_rate,
        would_stop_cycles=linalg.fold(jnp.logical_or, raw_rate > robot.TAU_RATE_STOP).astype(jnp.int32),
        dq_peak=jnp.abs(sig.qd), q_excursion_peak=linalg.fold(jnp.maximum, excursion),
        tau_e_peak=jnp.abs(y.tau_e), tau_n_peak=linalg.safe_norm(y.tau_e - linalg.mm(kin.J1.T, y.F_1e)),
        f_ext_peak=_external_force(kin.J1, y.tau_e),
        nonfinite=~linalg.fold(jnp.logical_and, jnp.isfinite(jnp.concatenate([c.d.qpos, c.d.qvel]))),
        limit=linalg.fold(jnp.logical_or, (q < ctx.q_lo - 0.01) | (q > ctx.q_hi + 0.01)), qpos=sig.d.qpos,
        mocap_pos=sig.mocap_pos)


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
    return new, _record(ctx, new, sig)


def make_rollout(scene: Scene, geo: Geometry, rs: RolloutSpec) -> Callable:
    """A pure function (params, scenario, variation, key) -> (Carry, Trajectory) for one rollout.

    ``scene`` is the controller's (nominal) model; the simulated one is it with the ModelVariation applied.
    """
    ctx = Context.make(scene, geo, rs)

    def rollout(sp: StudyParams, sc: Scenario, var: ModelVariation, key):
        depth = scenario.design_depth(sp.design_force, geo.neck_k, sp.factors, sp.controller.K1g[2], rs.force_limit)
        sc = scenario.at_depth(sc, depth)
        mx_sim = physics.simulated_model(scene, var)
        return record.scan(lambda c, k: cycle(ctx, c, sp, sc, mx_sim, key, k), initial(ctx, sp, sc, mx_sim, key),
                           rs.steps, rs.stride, Trajectory, remat=rs.remat, grad_window=rs.grad_window)

    return rollout
