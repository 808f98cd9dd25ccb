"""Energy tank that makes the controller passive (after Ferraguti et al. 2015, Dietrich et al. 2017, Michel
et al. 2022), and the passivity measures.

The tank stage: state ``TankState`` (the tank's energy T, the stiffness and set-points as applied, and the
passivity books).  Each cycle it is called three times: ``apply`` before the law (it moves the applied stiffness
toward the schedules' targets through ``stiffness.filtered`` and applies them and the modes' desired values),
``inject`` after it (it gates the law's non-passive torques) and ``settle`` after the simulator's step (it books
the work done and keeps the energy books the passivity measures read).  docs/design.md §6 derives
the accounting; in short, with the controller's storage

    V_c = ½ x̃1ᵀ K1 x̃1 + ½ K2 x̃2² + T                                                   [J]

and the power the law delivers to the arm on top of its model compensation, P_c = q̇ᵀ τ_c
(τ_c = τ − g − B q̇_f), the law is passive when V̇_c ≤ −P_c.  Every way it can inject energy is paid from T:

  * ``apply``: moving a set-point or raising a stiffness changes the springs' energy at a fixed state by
    ΔV = V(K_new, x_d,new) − V(K_old, x_d,old), evaluated exactly at the current (q, K, x_d).  Stiffness
    decreases are always applied (softening is the safe direction and returns energy to T); when T cannot pay
    for the rest, the set-point moves and stiffness rises are scaled by γ_s ∈ [0, 1] (they lag).
  * ``inject`` and ``settle``: the feed-forward torques (τ_d and the tracking terms Λ1 ẍ1d + μ11 ẋ1d + D1 ẋ1d)
    and the
    hierarchy's coupling: the strictly projected null-space torque τ2 delivers f2 (q̇1 − J2 Z1ᵀ v1), not the
    f2 q̇1 that its spring V2 accounts for (f2 = −K2 x̃2 − D2 q̇1).  Their work is paid from T; when T is low the feed-forward is scaled by γ_c and the coupling torque
    τ_cp = J2ᵀ f2 − τ2 is added with weight 1 − γ_c (the hierarchy is relaxed toward the unprojected, passive
    J2ᵀ f2).  γ_c is chosen from a bound on the step's injected work (``inject_gate``); after the step, ``settle``
    books the work actually
    done, Δqᵀ (τ_sent − τ_passive) over the step's joint displacement Δq, where τ_passive is the law with the
    feed-forward left out and the coupling compensated: the gated injection and whatever the robot interface's
    rate limiter and saturation changed.
  * The damping's work W = −Δqᵀ τ_damp: a fraction σ of it refills T when it dissipates (W > 0), capped at
    T_max; all of it is paid from T when it injects (W < 0: the damping acts on a filtered velocity).

Both gates are γ = s(E_a / band) φ(E_a / D) for a demand D > 0 [J] (s(E_a / band) for D ≤ 0, so that γ is
continuous in D) and available energy E_a = T − T_min, with
φ(r) = r − r²/4 for r < 2, else 1 (C¹, φ(r) ≤ r) and a smooth fade s over the band above the floor: the tank
pays γ D ≤ E_a, so T never goes below T_min, and γ = 1 (the law unchanged) whenever the tank is above the band
and holds at least twice the cycle's demand.  ``enabled`` = 0 keeps
the books (T may then go below T_min, to negative values) without gating.

Passivity measures of a rollout, taken every cycle by ``settle`` (``Books``),
≤ 0 for a passive rollout up to the sampled springs' exact error (``settle``, ``Books.sampling``), J:
  controller port:  max_t [V_c(t) − V_c(0) + ∫₀ᵗ q̇ᵀ τ_c dt]  (the work ∫ q̇ᵀτ_c dt summed exactly per step, as
                    Δqᵀ τ_c of the piecewise-constant torque; T counted only when the tank is on);
  closed loop:      max_t [H(t) − H(0) − ∫₀ᵗ q̇ᵀ τ_e dt], H = ½ q̇ᵀ M q̇ + V_c, with the controller's nominal
                    model (so model mismatch — the probe's mass, the joint damping the law compensates — shows).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core import linalg, so3
from hicjax.core.profiles import smoothstep
from hicjax.core.signals import Books, Context, Decoupled, Desired, Signals, TorqueInfo
from hicjax.control.controller import gated, passive_reference, pose_error
from hicjax.control.stiffness import filtered


class TankParams(NamedTuple):
    """Traced tank parameters.

    Attributes:
      enabled: () 1 → the gates act, 0 → the tank is only book-kept.
      T0: () initial energy [J].  T_max: () upper bound [J].  T_min: () floor [J].
      sigma: () fraction of the damping's dissipated power that refills the tank.
      band: () energy above T_min over which the gates fade the injections out [J].
      rise: () time over which the schedule's scale may return from 0 to 1 [s] (its decreases are immediate).
    """

    enabled: jax.Array
    T0: jax.Array
    T_max: jax.Array
    T_min: jax.Array
    sigma: jax.Array
    band: jax.Array
    rise: jax.Array


class TankState(NamedTuple):
    """energy: () [J].  K1: (6,), K2: () the stiffness applied.  p_d: (3,), R_d: (3, 3), q1_d: () the
    set-points applied [m, -, rad] (they lag the schedules and modes only while the tank is low).  g_s, g_c: ()
    the schedule's scale and the injection gate of the last cycle.  E_port: () ∫ q̇ᵀ τ_e dt so far [J].  W_c: ()
    the work the law has delivered to the arm so far, Σ Δqᵀ τ_c [J].  energy_c, E_port_c, W_c_c: () the rounding
    the float sums of the three left out (``linalg.compensated_add``: the books of a long rollout stay exact to a
    few ulps).  V0, H0: () the storages V_c and H of cycle 0 [J], which the passivity measures start from.

    The sampled springs' books (``settle``): V_s: () the springs' energy ½ x̃1ᵀK1x̃1 + ½K2x̃2² as applied this
    cycle, V_old: () the same at this cycle's state with the last cycle's stiffness and set-points (both from
    ``apply_targets``) [J]; last_V_s, last_V_lim: () the last cycle's V_s and joint-limit potential [J]; last_flow:
    () the last step's spring work Δqᵀτ_spring less the damping's share c W⁺ the tank kept out and the energy the
    tank's cap discarded [J]; S, S_c: () the sampled springs' net energy so far, Σ (R_k − c W⁺_k − cap_k) with R_k
    the exact zero-order-hold error of step k, and its rounding; err: () the running bound of the float rounding
    the per-step books carry [J per unit ε]."""

    energy: jax.Array
    K1: jax.Array
    K2: jax.Array
    p_d: jax.Array
    R_d: jax.Array
    q1_d: jax.Array
    g_s: jax.Array
    g_c: jax.Array
    E_port: jax.Array
    W_c: jax.Array
    energy_c: jax.Array
    E_port_c: jax.Array
    W_c_c: jax.Array
    V0: jax.Array
    H0: jax.Array
    V_s: jax.Array
    V_old: jax.Array
    last_V_s: jax.Array
    last_V_lim: jax.Array
    last_flow: jax.Array
    S: jax.Array
    S_c: jax.Array
    err: jax.Array


def initial_state(tp: TankParams, K1: jax.Array, K2: jax.Array, p_d: jax.Array, R_d: jax.Array, q1_d: jax.Array
                  ) -> TankState:
    """The tank at T0 with the stiffness K1 (6,), K2 () and the set-points p_d (3,), R_d (3, 3), q1_d () applied."""
    z = jnp.zeros((), K1.dtype)
    return TankState(energy=jnp.asarray(tp.T0, K1.dtype), K1=K1, K2=K2, p_d=p_d, R_d=R_d, q1_d=q1_d,
                     g_s=jnp.ones((), K1.dtype), g_c=jnp.ones((), K1.dtype), E_port=z, W_c=z, energy_c=z, E_port_c=z,
                     W_c_c=z, V0=z, H0=z, V_s=z, V_old=z, last_V_s=z, last_V_lim=z, last_flow=z, S=z, S_c=z, err=z)


def init(ctx: Context, sp, sig: Signals) -> tuple[TankState, Signals]:
    """The schedules' first targets and the pose before the first cycle applied."""
    kin = sig.dec.kin
    return initial_state(sp.tank, sig.K1_target, sig.K2_target, kin.p, kin.R, sig.q[0]), sig


def apply(ctx: Context, state: TankState, sp, sig: Signals) -> tuple[TankState, Signals]:
    """The applied stiffness one filter step toward the schedules' targets, then applied with the modes'
    set-points through the tank (``apply_targets``)."""
    c, kin, dt = sp.controller, sig.dec.kin, ctx.dt
    K1 = filtered(sig.K1_target, state.K1, c.stiffness_filter, c.stiffness_rise, dt)
    K2 = filtered(sig.K2_target, state.K2, c.stiffness_filter, c.stiffness_rise, dt)
    state, des, x1_err = apply_targets(state, sp.tank, K1, K2, sig.des, kin.p, kin.R, sig.q[0], dt)
    return state, sig._replace(des=des, K1=state.K1, K2=state.K2, x1_err=x1_err)


def inject(ctx: Context, state: TankState, sp, sig: Signals) -> tuple[TankState, Signals]:
    """The injection gate γ_c of the coming step (``inject_gate``) and the law's command gated by it."""
    bound = injection_bound(sig.dec, sig.qd, sig.info, sig.y.tau_e, ctx.dt)
    g_c = inject_gate(state, sp.tank, bound, ctx.dt)
    return state._replace(g_c=g_c), sig._replace(tau_raw=gated(sig.info, g_c))


FLOAT_ULPS = 32  # the books' float rounding, in ε of their magnitude: V_c (≤ 12 terms summed afresh each cycle),
#                  V_c(0), the compensated W_c and S (a few ε each), and the differences that form the measure


def settle(ctx: Context, state: TankState, sp, sig: Signals) -> tuple[TankState, Signals]:
    """After the step: the work the sent torque did beyond the passive reference and the damping's work
    booked (``book``); the storages V_c, H of the cycle's state, the port energy and the law's work, the
    passivity measure at this cycle and its exact balance (``Books``).

    The balance: per step k, V_c(k+1) − V_c(k) + Δqᵀτ_c = R_k − c W⁺_k − cap_k for a law whose every injection the
    tank books (docs/design.md §6), where R_k = V(q_k+1) − V(q_k) + Δqᵀτ_spring — the springs held over the step,
    V with the stiffness and set-points of cycle k (``apply_targets``' V_old at k+1) — is the zero-order hold's
    exact error, c W⁺ the damping's dissipated share the tank does not take back (c = 1 − σ·enabled) and cap the
    energy the tank's cap discards.  S(t) = Σ_{k<t} (R_k − c W⁺_k − cap_k) is summed from the steps' small
    differences (compensated), so the residual passivity − S carries only the float rounding of the books, a
    running bound of which is ``Books.tol``: an unbooked injection shows in the residual however much the damping
    dissipated elsewhere."""
    kin, info, sent, qd, tp = sig.dec.kin, sig.info, sig.sent, sig.qd, sp.tank
    V_c = state.V_s + info.V_lim + tp.enabled * state.energy
    H = 0.5 * linalg.mm(qd, linalg.mm(kin.M, qd)) + V_c
    dq = sig.d_next.qpos[:7] - sig.q  # the step's joint displacement: the work of the held torque τ is Δqᵀτ
    W_diss = -linalg.mm(dq, info.tau_damp)
    tau_inj = sent.tau - passive_reference(info)
    new, cap = book(state, tp, linalg.mm(dq, tau_inj), W_diss)
    tau_c = sent.tau - kin.g - sp.controller.friction_comp * kin.B * sig.y.qd_f  # the law beyond its model terms
    E_port, E_port_c = linalg.compensated_add(state.E_port, state.E_port_c, ctx.dt * linalg.mm(qd, sig.y.tau_e_true))
    W_c, W_c_c = linalg.compensated_add(state.W_c, state.W_c_c, linalg.mm(dq, tau_c))
    first = sig.k == 0
    V0, H0 = jnp.where(first, V_c, state.V0), jnp.where(first, H, state.H0)
    # the last step's balance term R − c W⁺ − cap, now that the springs' energy after it is known
    dV, dV_lim = state.V_old - state.last_V_s, info.V_lim - state.last_V_lim
    b = jnp.where(first, 0.0, dV + dV_lim + state.last_flow)
    S, S_c = linalg.compensated_add(state.S, state.S_c, b)
    c = 1.0 - tp.sigma * tp.enabled
    flow = linalg.mm(dq, info.tau_spring) - c * jnp.maximum(W_diss, 0.0) - tp.enabled * cap
    # the rounding of this step's dot products (≤ 7 ε Σ|Δq||τ| each) and of the balance term's sums
    step_err = 8.0 * linalg.mm(jnp.abs(dq), jnp.abs(tau_c) + jnp.abs(info.tau_spring) + jnp.abs(info.tau_damp)
                               + jnp.abs(tau_inj)) + 4.0 * (jnp.abs(dV) + jnp.abs(dV_lim) + jnp.abs(state.last_flow))
    new = new._replace(E_port=E_port, E_port_c=E_port_c, W_c=W_c, W_c_c=W_c_c, V0=V0, H0=H0, last_V_s=state.V_s,
                       last_V_lim=info.V_lim, last_flow=flow, S=S, S_c=S_c, err=state.err + step_err)
    passivity = V_c - V0 + state.W_c
    eps = jnp.finfo(V_c.dtype).eps
    tol = eps * (FLOAT_ULPS * (jnp.abs(V_c) + jnp.abs(V0) + jnp.abs(state.W_c) + jnp.abs(S)) + state.err)
    books = Books(V_c=V_c, H=H, W_c=state.W_c, passivity=passivity, passivity_loop=H - H0 - state.E_port,
                  sampling=S, residual=passivity - S, tol=tol)
    return new, sig._replace(books=books)


def spring_energy(K1: jax.Array, x1_err: jax.Array, K2: jax.Array, x2_err: jax.Array) -> jax.Array:
    """½ x̃1ᵀ K1 x̃1 + ½ K2 x̃2² [J] for diagonal K1 (6,) (isotropic in rotation, so ½ k ‖θ‖² is the potential
    of the torque −k θ for θ = rotvec(R R_dᵀ)) and K2 ()."""
    return 0.5 * linalg.fold(jnp.add, K1 * x1_err**2) + 0.5 * K2 * x2_err**2


def gate(available: jax.Array, demand: jax.Array, band: jax.Array) -> jax.Array:
    """γ ∈ [0, 1] with γ·demand ≤ available [J]: s(available / band) · φ(available / demand), with the fade
    s(u) = 3u² − 2u³ on [0, 1] (1 above) and φ(r) = r − r²/4 below r = 2, else 1 (φ = 1 for demand ≤ 0: energy
    returned to the tank needs no payment).  φ alone would keep the tank above its floor but switch the injection
    off within a few cycles when a large demand meets a low tank (a 3 N m step of the coupling torque in one
    cycle, measured); the fade over the band spreads that over the time the tank takes to cross it.  The fade
    also applies to a demand ≤ 0, so γ is continuous in the demand: a low tank whose demand changes sign from
    cycle to cycle (the coupling's power oscillating about 0) would otherwise toggle γ between 1 and s, and the
    command with it (an 11 N m step on joint 1, measured on the default mix)."""
    a = jnp.maximum(available, 0.0)
    # r = a / demand < 2, tested without dividing: the division sees only the demands it is used for (a tiny
    # demand's a / demand² would be inf in the untaken branch, and its derivative 0 · inf = NaN)
    paying = (demand > 0) & (a < 2.0 * demand)
    r = a / jnp.where(paying, demand, 1.0)
    return smoothstep(a / band) * jnp.where(paying, r - 0.25 * r**2, 1.0)


def _gated_scale(state: TankState, tp: TankParams, demand: jax.Array, previous: jax.Array, dt: float) -> jax.Array:
    """The tank's scale for a demand [J] (1 when the tank is off), whose rises from ``previous`` take at least
    ``tp.rise`` (a lagging set-point or injection catches up over ``rise``, not in one cycle)."""
    g = 1.0 - tp.enabled * (1.0 - gate(state.energy - tp.T_min, demand, tp.band))
    return jnp.minimum(g, previous + dt / tp.rise)


def apply_targets(state: TankState, tp: TankParams, K1_target: jax.Array, K2_target: jax.Array, des: Desired,
                  p: jax.Array, R: jax.Array, q1: jax.Array, dt: float = 0.001
                  ) -> tuple[TankState, Desired, jax.Array]:
    """Applies the stiffness schedules and the modes' set-points through the tank.

    Args:
      K1_target (6,), K2_target (): the schedules' stiffness.  des: the modes' desired values.
      p (3,), R (3, 3), q1 (): the current TCP pose and joint-1 angle.
    Returns:
      (new state, the desired values applied, x̃1 (6,) to the applied set-point).
    """
    V_old = spring_energy(state.K1, pose_error(p, R, state.p_d, state.R_d), state.K2, q1 - state.q1_d)
    dK1, dK2 = K1_target - state.K1, K2_target - state.K2
    demand = spring_energy(K1_target, pose_error(p, R, des.p, des.R), K2_target, q1 - des.q1) - V_old
    g = _gated_scale(state, tp, demand, state.g_s, dt)
    K1 = state.K1 + jnp.minimum(dK1, 0.0) + g * jnp.maximum(dK1, 0.0)
    K2 = state.K2 + jnp.minimum(dK2, 0.0) + g * jnp.maximum(dK2, 0.0)
    full = g >= 1.0
    p_d = jnp.where(full, des.p, state.p_d + g * (des.p - state.p_d))
    R_d = jnp.where(full, des.R, linalg.mm(so3.exp(g * so3.log(linalg.mm(des.R, state.R_d.T))), state.R_d))
    q1_d = jnp.where(full, des.q1, state.q1_d + g * (des.q1 - state.q1_d))
    x1_err = pose_error(p, R, p_d, R_d)
    V_s = spring_energy(K1, x1_err, K2, q1 - q1_d)
    paid = V_s - V_old  # [J], exact at this state
    energy, energy_c = linalg.compensated_add(state.energy, state.energy_c, -paid)
    new = state._replace(energy=energy, energy_c=energy_c, K1=K1, K2=K2, p_d=p_d, R_d=R_d, q1_d=q1_d, g_s=g,
                         V_s=V_s, V_old=V_old)
    return new, des._replace(p=p_d, R=R_d, q1=q1_d), x1_err


def injection_bound(dec: Decoupled, qd: jax.Array, info: TorqueInfo, tau_e: jax.Array, dt: float) -> jax.Array:
    """A bound [J] on the work the injection torque τ_inj = τ_ff − τ_cp does over the coming step, per unit γ.

    The work is γ Δqᵀ τ_inj, and the step's Δq depends on the torque itself (semi-implicit Euler: Δq = dt q̇⁺,
    q̇⁺ = q̇ + dt q̈).  With the nominal prediction q̇_p = q̇ + dt M⁻¹(τ_passive − g − C q̇ − B q̇ + τ̂_e) of the
    velocity without the injection,
        W(γ) = γ dt q̇_pᵀ τ_inj + γ² dt² τ_injᵀ M⁻¹ τ_inj ≤ γ · dt (q̇_pᵀ τ_inj + dt τ_injᵀ M⁻¹ τ_inj).
    (A gate on dt q̇ᵀ τ_inj alone lets every velocity reversal through at γ = 1 and drains the tank below its
    floor: tests/test_factors_modes_tank.py.)

    Args:
      dec: the decoupled dynamics of this cycle.  qd: (7,) joint velocity.  info: the law's terms.
      tau_e: (7,) the external torque estimate.  dt: control period [s].
    """
    kin = dec.kin
    tau_inj = info.tau_ff - info.tau_cp
    rhs = passive_reference(info) - kin.g - linalg.mm(dec.C, qd) - kin.B * qd + tau_e
    qdd, Minv_tau = linalg.cho_solve(dec.M_chol, jnp.stack([rhs, tau_inj], axis=1)).T  # one solve for both
    return dt * (linalg.mm(qd + dt * qdd, tau_inj) + dt * linalg.mm(tau_inj, Minv_tau))


def inject_gate(state: TankState, tp: TankParams, demand: jax.Array, dt: float = 0.001) -> jax.Array:
    """γ_c ∈ [0, 1], the weight of the feed-forward and strict-coupling torques (``controller.gated``), for the
    step's injection bound ``demand`` [J] (``injection_bound``); its rises take at least ``rise``."""
    return _gated_scale(state, tp, demand, state.g_c, dt)


def book(state: TankState, tp: TankParams, W_inj: jax.Array, W_diss: jax.Array) -> tuple[TankState, jax.Array]:
    """Books the step just taken: the work W_inj [J] the sent torque did beyond the passive reference law (the
    gated injection and whatever the robot interface changed), and the damping's work W_diss [J]: a fraction σ
    of it when it dissipates, all of it when it injects (W_diss < 0: the damping acts on a filtered velocity, so at
    a velocity reversal its force can do positive work on the arm, which the passive reference does not pay for
    itself); capped at T_max.  Returns (the state, the energy the cap discarded [J] ≥ 0)."""
    energy, c = linalg.compensated_add(state.energy, state.energy_c,
                                       -W_inj + tp.sigma * jnp.maximum(W_diss, 0.0) + jnp.minimum(W_diss, 0.0))
    capped = energy > tp.T_max
    cap = jnp.where(capped, (energy - tp.T_max) + c, 0.0)
    return state._replace(energy=jnp.where(capped, tp.T_max, energy), energy_c=jnp.where(capped, 0.0, c)), cap
