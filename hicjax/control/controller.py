"""The unified interaction controller's torque law (paper §IV-A, eqs. controller, τ_d, τ1, τ2).

The controller stage: state ``ControllerState`` (the main-task damping torque applied last cycle).  Inputs per cycle: the decoupled dynamics (``dynamics.decouple``), q̇ (and its
filtered value for the damping), the desired values, the applied stiffness, τ_e.  Output: ``Signals.info``, a
``TorqueInfo``: the raw command and its terms (the tank gates it, the robot interface then limits it).

    τ = g + B q̇ + τ_d + τ1 + τ2 [− τ_e]
    τ_d = J̄1ᵀ μ12 v2 + J̄2ᵀ μ21 v1                       (no power: τ_dᵀ q̇ = 0)
    τ1  = J̄1ᵀ (Λ1 ẍ1d + μ11 ẋ1d − K1 x̃1 − D1 (ẋ1 − ẋ1d))  (tracking; ẋ1d = ẍ1d = 0 gives regulation)
    τ2  = J̄2ᵀ Z2 J2ᵀ (−K2 x̃2 − D2 ẋ2)

x̃1 = (p − p_d, rotvec(R R_dᵀ)) is the pose error in the world frame, consistent with J1's angular rows.
The paper's tracking form adds ẍ1d, an acceleration, to forces; we scale it by the task inertia Λ1 and add
μ11 ẋ1d, which is Ott's tracking form in decoupled coordinates (the two agree when ẍ1d = ẋ1d = 0).
Ablation ``kinematic_null`` = 1, in the style of common Cartesian impedance controllers (e.g. Franka's
example): τ2 = (I − J1ᵀ J1ᵀ⁺) J2ᵀ(−K2 x̃2 − D2 ẋ2) = Z2ᵀ Z2 J2ᵀ(...), the kinematic (not dynamically
consistent) projector onto null(J1), and the full Coriolis compensation C q̇ in place of τ_d.
B q̇ cancels the model's viscous joint damping (friction compensation, on by default), so the arm the law
acts on is the paper's friction-free M q̈ + C q̇ + g = τ + τ_e; uncompensated, the damping torque −B q̇ is
not in the null space and disturbs the main task during null-space motion more than τ_d removes.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core import linalg, so3
from hicjax.core.signals import Context, Decoupled, Desired, Signals, TorqueInfo
from hicjax.control.stiffness import root


class ControllerParams(NamedTuple):
    """Traced controller parameters (sweepable, differentiable).

    Attributes:
      K1g: (6,) maximum main-task stiffness, translation [N/m] then rotation [N m/rad].
      K2g: () maximum secondary-task (q1) stiffness [N m/rad].
      zeta: () damping ratio for the Λ-scaled damping rule.
      lambda_damping: () 0 → the paper's d = 2√k (unit-mass "critical"), 1 → ζ-damping on the task
        inertia Λ (D = ζ (Λ^½ K^½ + K^½ Λ^½)); values between blend the two.
      use_tau_d: () 1 → the decoupling compensation τ_d is applied, 0 → left out (ablation).
      cancel_external: () 1 → subtract the measured τ_e as the printed law does (docs/design.md §3), 0 → not.
      friction_comp: () 1 → add B q̇ to cancel the joint damping, 0 → not.
      kinematic_null: () 0 → the dynamically consistent law, 1 → kinematic null-space projection with
        C q̇ compensation instead of τ_d (ablation; see the module docstring).
      stiffness_filter: () time constant [s] of the first-order filter between the stiffness schedules and the
        applied stiffness while it falls (``stiffness.filtered``); 0: none.  stiffness_rise: () [s] its time
        constant while the stiffness rises.
      velocity_filter: () time constant [s] of the first-order filter of the joint velocity the damping acts on
        (``sensing``); 0: none.
      limit_margin [rad], limit_stiffness [N m/rad], limit_damping [N m s/rad]: the joint-limit zone and its
        spring-damper, applied in the null space (``joint_limit_torque``).
      damping_rate: () [N m/s] bound on the rate of each joint's main-task damping torque J1ᵀ(−D1 ẋ1,f)
        (``rate_bounded``); 0: none.
    """

    K1g: jax.Array
    K2g: jax.Array
    zeta: jax.Array
    lambda_damping: jax.Array
    use_tau_d: jax.Array
    cancel_external: jax.Array
    friction_comp: jax.Array
    kinematic_null: jax.Array
    stiffness_filter: jax.Array
    stiffness_rise: jax.Array
    velocity_filter: jax.Array
    limit_margin: jax.Array
    limit_stiffness: jax.Array
    limit_damping: jax.Array
    damping_rate: jax.Array


class ControllerState(NamedTuple):
    """tau_D1: (7,) the main-task damping torque J1ᵀ(−D1 ẋ1,f) the law applied last cycle [N m]."""

    tau_D1: jax.Array


def rate_bounded(tau: jax.Array, last: jax.Array, rate: jax.Array, dt: float) -> jax.Array:
    """``tau`` (7,) moved from ``last`` by at most rate·dt per joint [N m] (rate [N m/s]; 0: ``tau`` itself).

    The main-task damping acts on the joint velocity, which steps when the probe meets the neck or the neck a
    sneeze throws meets the probe: the contact's impulse changes ẋ1 within a cycle, and the damping force
    D1 ẋ1,f follows through the velocity filter, ramping the command past Franka's 1,000 N m/s for 5–7 cycles
    (1,397 N m/s on joint 4, measured; a slower filter lags the damping behind the arm in every cycle instead).
    Bounded here, the damping meets an impact at the bounded rate and is otherwise unchanged; the tank books
    the bounded damping's work like any damping's (σ of what it dissipates, all of what it injects)."""
    step = rate * dt
    return jnp.where(rate > 0, last + jnp.clip(tau - last, -step, step), tau)


def pose_error(p: jax.Array, R: jax.Array, p_d: jax.Array, R_d: jax.Array) -> jax.Array:
    """x̃1 (6,): position error and the rotation vector of R R_dᵀ, world frame."""
    return jnp.concatenate([p - p_d, so3.log(linalg.mm(R, R_d.T))])


def joint_limit_torque(q: jax.Array, qd: jax.Array, q_lo: jax.Array, q_hi: jax.Array, params: ControllerParams
                       ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(its spring τ_k (7,) and damping τ_b (7,) [N m], the potential V_lim () [J]) of the joint-limit push-back:
    inside the zone of width m = limit_margin before a joint's limit, a spring −k e and a damping −d (|e|/m) q̇
    that ramps in with the depth e into the zone; exactly zero outside.  The law applies its null-space part (so
    the main task is not disturbed): the compliant null space a touch swings (K2 drops with a_n) or avoiding
    moves would otherwise carry a joint past its limit (7 of 16 randomized experiment-2 rollouts did, measured).
    The damping acts on the filtered velocity like the law's other damping, so it can inject at a reversal: the
    tank books it with them (``TorqueInfo.tau_damp``)."""
    m = params.limit_margin
    e = jnp.maximum(q - (q_hi - m), 0.0) - jnp.maximum((q_lo + m) - q, 0.0)  # signed depth into a zone [rad]
    tau_k = -params.limit_stiffness * e
    tau_b = -params.limit_damping * jnp.minimum(jnp.abs(e) / m, 1.0) * qd
    return tau_k, tau_b, 0.5 * params.limit_stiffness * linalg.fold(jnp.add, e**2)


def _sqrtm_spd(A: jax.Array) -> jax.Array:
    w, V = jnp.linalg.eigh(A)
    return (V * jnp.sqrt(jnp.maximum(w, 0.0))) @ V.T


def damping(K1: jax.Array, K2: jax.Array, dec: Decoupled, params: ControllerParams, inertia_damping: bool = True
            ) -> tuple[jax.Array, jax.Array]:
    """D1 (6, 6) and D2 () for diagonal stiffnesses K1 (6,), K2 ().

    The paper's rule d_ij = 2√k_ij, blended by ``lambda_damping`` with ζ-damping on the task inertia:
    D = ζ (Λ^½ K^½ + K^½ Λ^½), which is 2ζ√(λk) when Λ is diagonal.  ``inertia_damping`` (static) False
    skips Λ1^½ — an eigendecomposition, a fifth of the law's time on a GPU (bench notes) — and returns the
    paper's rule; the caller sets it False only where ``lambda_damping`` is 0.
    """
    sK1, sK2 = root(K1), root(K2)  # √(K + ε): a finite derivative at K = 0
    D1_paper, D2_paper = jnp.diag(2.0 * sK1), 2.0 * sK2
    if not inertia_damping:
        return D1_paper, D2_paper
    sL1 = _sqrtm_spd(dec.Lam[:6, :6])
    D1_lam = params.zeta * (sL1 * sK1[None, :] + sK1[:, None] * sL1)
    D2_lam = 2.0 * params.zeta * jnp.sqrt(dec.Lam[6, 6]) * sK2
    w = params.lambda_damping
    return (1 - w) * D1_paper + w * D1_lam, (1 - w) * D2_paper + w * D2_lam


def torque(dec: Decoupled, qd: jax.Array, q1: jax.Array, des: Desired, K1: jax.Array, K2: jax.Array,
           params: ControllerParams, *, tau_e: jax.Array | None = None,
           x1_err: jax.Array | None = None, qd_damping: jax.Array | None = None,
           inertia_damping: bool = True, q: jax.Array | None = None, q_range: tuple | None = None,
           tau_D1_last: jax.Array | None = None, dt: float = 0.001) -> TorqueInfo:
    """The control torque at one state.

    Args:
      dec: decoupled quantities at (q, q̇) (``dynamics.decouple``).
      qd: (7,) joint velocity [rad/s].  q1: () joint-1 angle x2 [rad].
      des: desired values.  K1: (6,) and K2: () current stiffness (after the factor schedules).
      params: controller parameters.
      tau_e: (7,) measured external torque, used only when ``params.cancel_external`` is nonzero.
      x1_err: (6,) x̃1 when the caller has it already (``pose_error``), else computed here.
      qd_damping: (7,) the joint velocity the damping terms and the friction compensation act on (a low-pass
        filtered q̇, so that an impact's velocity jump does not step the command); q̇ when None.
      inertia_damping: static; see ``damping``.
      q: (7,) joint angles and q_range: ((7,), (7,)) their limits [rad], for the joint-limit torque
        (``joint_limit_torque``); none when None.
      tau_D1_last: (7,) the main-task damping torque of the last cycle, whose change ``params.damping_rate`` bounds
        (``rate_bounded``) over the control period dt [s]; unbounded when None.
    """
    mm = linalg.mm
    J1 = dec.kin.J1
    D1, D2 = damping(K1, K2, dec, params, inertia_damping)
    if x1_err is None:
        x1_err = pose_error(dec.kin.p, dec.kin.R, des.p, des.R)
    qd_damping = qd if qd_damping is None else qd_damping
    x1_dot = mm(J1, qd_damping)
    Lam1, mu11, mu12, mu21 = dec.Lam[:6, :6], dec.mu[:6, :6], dec.mu[:6, 6:], dec.mu[6:, :6]
    v1, v2 = dec.v[:6], dec.v[6:]
    F1_ff = mm(Lam1, des.a) + mm(mu11, des.v) + mm(D1, des.v)
    tau_D1 = mm(-mm(D1, x1_dot), J1)
    if tau_D1_last is not None:
        tau_D1 = rate_bounded(tau_D1, tau_D1_last, params.damping_rate, dt)
    tau_K1 = mm(-K1 * x1_err, J1)
    tau1 = tau_K1 + tau_D1
    x2_err, x2_dot = q1 - des.q1, qd_damping[0]
    Z2J2T = dec.Z2[0, 0]  # Z2 J2ᵀ with J2 = e1ᵀ
    w = params.kinematic_null
    projector = (1 - w) * dec.Jbar2[0] + w * dec.Z2[0]  # J̄2ᵀ, or Z2ᵀ for the kinematic projector Z2ᵀZ2
    f2 = -K2 * x2_err - D2 * x2_dot
    tau2 = projector * Z2J2T * f2
    tau_k, tau_b, V_lim = jnp.zeros_like(tau2), jnp.zeros_like(tau2), jnp.zeros((), tau2.dtype)
    if q is not None:
        tau_k, tau_b, V_lim = joint_limit_torque(q, qd_damping, *q_range, params)
    tau_lim = tau_k + tau_b
    tau2 = tau2 + projector * mm(dec.Z2[0], tau_lim)  # its null-space part: J̄2ᵀ Z2 τ_lim
    tau_d = ((1 - w) * params.use_tau_d * (mm(mu12[:, 0] * v2[0], J1) + dec.Jbar2[0] * mm(mu21[0], v1))
             + w * mm(dec.C, qd))
    tau_ff = tau_d + mm(F1_ff, J1)
    tau_cp = jnp.zeros_like(tau2).at[0].set(f2) + tau_lim - tau2
    tau_cmd = dec.kin.g + params.friction_comp * dec.kin.B * qd_damping + tau_ff + tau1 + tau2
    if tau_e is not None:
        tau_cmd = tau_cmd - params.cancel_external * tau_e
    # the passive reference (tau_cmd − tau_ff + tau_cp) split into its springs and its dampers (tank.py)
    tau_spring = tau_K1.at[0].add(-K2 * x2_err) + tau_k
    tau_damp = tau_D1.at[0].add(-D2 * x2_dot) + tau_b
    return TorqueInfo(tau_cmd=tau_cmd, x1_err=x1_err, x2_err=x2_err, tau_ff=tau_ff, tau_cp=tau_cp,
                      tau_spring=tau_spring, tau_damp=tau_damp, tau_D1=tau_D1, V_lim=V_lim)


def init(ctx: Context, sp, sig: Signals) -> tuple[ControllerState, Signals]:
    """Before the first cycle the arm is at rest: no damping torque."""
    return ControllerState(tau_D1=jnp.zeros_like(sig.qd)), sig


def step(ctx: Context, state: ControllerState, sp, sig: Signals) -> tuple[ControllerState, Signals]:
    """The law at the cycle's state with the applied stiffness and set-points (``Signals.des``, ``x1_err``)."""
    y = sig.y
    info = torque(sig.dec, sig.qd, sig.q[0], sig.des, sig.K1, sig.K2, sp.controller, tau_e=y.tau_e,
                  x1_err=sig.x1_err, qd_damping=y.qd_f, inertia_damping=ctx.rs.inertia_damping, q=sig.q,
                  q_range=(ctx.q_lo, ctx.q_hi), tau_D1_last=state.tau_D1, dt=ctx.dt)
    return ControllerState(tau_D1=info.tau_D1), sig._replace(info=info)


def gated(info: TorqueInfo, g: jax.Array) -> jax.Array:
    """τ_cmd (7,) with the feed-forward scaled by the tank's γ_c = g and the hierarchy relaxed by 1 − g:
    τ_cmd − (1 − g) τ_ff + (1 − g) τ_cp; τ_cmd itself at g = 1 (``tank.inject_gate``)."""
    return jnp.where(g >= 1.0, info.tau_cmd, info.tau_cmd + (1.0 - g) * (info.tau_cp - info.tau_ff))


def passive_reference(info: TorqueInfo) -> jax.Array:
    """τ_cmd (7,) without the feed-forward and with the hierarchy's coupling compensated, τ_cmd − τ_ff + τ_cp:
    the law whose power the springs and the damping account for (tank.py)."""
    return info.tau_cmd - info.tau_ff + info.tau_cp
