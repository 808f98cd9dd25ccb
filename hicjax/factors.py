"""Human-intention weighting factors and the stiffness schedules (paper §IV-B).

The factors stage: no state.  Inputs per cycle: the sensed distances d_h, d_b, d_p, the force ᴱf_z, τ_e and
the F/T wrench.  Outputs: the five factors (``factors``) and, through ``scheduled``, ``stiffness`` and
``filtered``, the stiffness targets K1 (6,), K2 () the tank then applies.

Every function is smooth and differentiable in its inputs, in every threshold and in the exponent p of the
basic function (and its per-factor multiples), including at s = 0 and for very large s.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.linalg import mm, safe_norm

_S_MIN = 1e-12  # below this s counts as 0: b(s) = 1 − s^p differs from 1 by < 1e-60 for p ≥ 5


def basic(s: jax.Array, p: jax.Array) -> jax.Array:
    """b(s) = 1/(1 + s^p) for s ≥ 0 and 1 for s < 0 (paper: p = 6).

    Computed as sigmoid(−p ln s), which neither overflows for large s nor loses its gradient in p.
    """
    pos = s > _S_MIN
    log_s = jnp.log(jnp.where(pos, s, 1.0))
    return jnp.where(pos, jax.nn.sigmoid(-p * log_s), 1.0)


class FactorParams(NamedTuple):
    """Traced shape parameters of the five factors.

    Attributes:
      p: () exponent of b(s).  p_scale: (5,) per-factor multiples of p (a_h, a_p, a_f, a_n, a_b): factor i uses
        b(s) = 1/(1 + s^(p p_scale[i])), the same family with its own steepness.
      r_h: () hand–probe distance scale [m].  r_b: () hand–body distance scale [m].
      r_p: () radius of the neck region [m].  x_top, x_bottom: () its ends along the neck axis [m].
      f_0: () contact-force threshold [N].  tau_0: () null-space torque threshold [N m].
    """

    p: jax.Array
    p_scale: jax.Array
    r_h: jax.Array
    r_b: jax.Array
    r_p: jax.Array
    x_top: jax.Array
    x_bottom: jax.Array
    f_0: jax.Array
    tau_0: jax.Array


class Factors(NamedTuple):
    """The five weighting factors, each in [0, 1]."""

    a_h: jax.Array
    a_p: jax.Array
    a_f: jax.Array
    a_n: jax.Array
    a_b: jax.Array


def a_h(d_h: jax.Array, fp: FactorParams) -> jax.Array:
    """Probe grasped: b(d_h / r_h), d_h = hand–probe distance [m]."""
    return basic(d_h / fp.r_h, fp.p * fp.p_scale[0])


def a_b(d_b: jax.Array, fp: FactorParams) -> jax.Array:
    """Doctor close to the arm: b(d_b / r_b), d_b = least hand–link distance [m]."""
    return basic(d_b / fp.r_b, fp.p * fp.p_scale[4])


def a_p(d_p: jax.Array, fp: FactorParams) -> jax.Array:
    """Probe near the neck: d_p (3,) = probe position in the neck frame [m]; the neck region is the cylinder
    of radius r_p about the neck frame's x axis between x_bottom and x_top."""
    p = fp.p * fp.p_scale[1]
    radial = basic(safe_norm(d_p[1:]) / fp.r_p, p)
    half = 0.5 * (fp.x_top - fp.x_bottom)
    axial = basic(jnp.abs(d_p[0] - 0.5 * (fp.x_top + fp.x_bottom)) / half, p)
    return radial * axial


def a_f(f_z: jax.Array, fp: FactorParams) -> jax.Array:
    """Contact kept: 1 − b(ᴱf_z / f_0), ᴱf_z = probe force on the patient along the probe axis [N]."""
    return 1.0 - basic(f_z / fp.f_0, fp.p * fp.p_scale[2])


def a_n(tau_e: jax.Array, J1: jax.Array, F_1e: jax.Array, fp: FactorParams) -> jax.Array:
    """Null-space contact: 1 − b(|τ_n| / τ_0), τ_n = τ_e − J1ᵀ F_1e.

    Args:
      tau_e: (7,) external joint torque [N m].  J1: (6, 7).  F_1e: (6,) external wrench at the TCP
        measured by the wrist F/T sensor (world frame, force over torque) [N, N m].
    """
    return 1.0 - basic(safe_norm(tau_e - mm(J1.T, F_1e)) / fp.tau_0, fp.p * fp.p_scale[3])


def factors(d_h, d_b, d_p, f_z, tau_e, J1, F_1e, fp: FactorParams) -> Factors:
    """All five factors from the sensed quantities."""
    return Factors(a_h=a_h(d_h, fp), a_p=a_p(d_p, fp), a_f=a_f(f_z, fp), a_n=a_n(tau_e, J1, F_1e, fp),
                   a_b=a_b(d_b, fp))


class Thresholds(NamedTuple):
    """Mode thresholds of Algorithm 1 (traced).  eps is a position error [m]."""

    a_ht: jax.Array
    a_pt: jax.Array
    a_ft: jax.Array
    a_nt: jax.Array
    a_bt: jax.Array
    eps: jax.Array


def scheduled(f: Factors, th: Thresholds, hard_switch: jax.Array) -> Factors:
    """The factors the stiffness schedule uses: the smooth ones (hard_switch = 0) or steps at the thresholds
    (hard_switch = 1: the hard-switching baseline the paper argues against)."""
    step = lambda a, t: jnp.where(a >= t, 1.0, 0.0)
    mix = lambda a, t: (1.0 - hard_switch) * a + hard_switch * step(a, t)
    return Factors(a_h=mix(f.a_h, th.a_ht), a_p=mix(f.a_p, th.a_pt), a_f=mix(f.a_f, th.a_ft),
                   a_n=mix(f.a_n, th.a_nt), a_b=mix(f.a_b, th.a_bt))


def stiffness(f: Factors, K1g: jax.Array, K2g: jax.Array, paper_law: jax.Array, an_compliance: jax.Array = 1.0
              ) -> tuple[jax.Array, jax.Array]:
    """Stiffness schedules K1 (6,), K2 ().

    paper_law = 1: the printed K1 = (1−a_h)(1−a_f)(1−a_p) K1g, which is ≈ 0 whenever the probe is at the
    neck (a_p ≈ 1).  paper_law = 0 (default): K1 = (1−a_h)(1−a_f) K1g, matching experiment 1 where k_d1 is
    at its full value while scanning and drops with a_h and a_f; a_p then only gates the modes (docs/design.md §3).
    K2 = (1−a_h)(1−a_n) K2g in both; an_compliance = 0 leaves the a_n drop out (an ablation).
    """
    gate_p = 1.0 - paper_law * f.a_p
    K1 = (1.0 - f.a_h) * (1.0 - f.a_f) * gate_p * K1g
    K2 = (1.0 - f.a_h) * (1.0 - an_compliance * f.a_n) * K2g
    return K1, K2


class PerMode(NamedTuple):
    """Fixed impedances per mode (the prior-work baseline: one separately tuned impedance controller per mode,
    switched with the mode).  weight: () 1 → used instead of the factor schedules.  K1_scale: (6 modes, 6),
    K2_scale: (6 modes,) multiples of K1g, K2g (``mode_table``)."""

    weight: jax.Array
    K1_scale: jax.Array
    K2_scale: jax.Array


def mode_table(K1z_scan: float) -> tuple[list, list]:
    """(K1 scales (6, 6), K2 scales (6,)) per mode, in modes.MODE_NAMES order: waiting and recovery stiff;
    scanning, avoiding and contacting stiff with the probe axis at K1z_scan (the scale the factor schedule
    settles at on the target force, so both laws scan alike); guiding free; contacting's null space free."""
    stiff, scan = [1.0] * 6, [1.0, 1.0, K1z_scan, 1.0, 1.0, 1.0]
    return [stiff, scan, stiff, [0.0] * 6, scan, scan], [1.0, 1.0, 1.0, 0.0, 1.0, 0.0]


def mode_stiffness(mode: jax.Array, pm: PerMode, K1g: jax.Array, K2g: jax.Array) -> tuple[jax.Array, jax.Array]:
    """K1 (6,), K2 () of the per-mode impedance for the mode (int32)."""
    return pm.K1_scale[mode] * K1g, pm.K2_scale[mode] * K2g


SQRT_EPS = 1e-6  # [N/m] keeps √(k + ε) differentiable at k = 0 (a free axis)


def filtered(K_target: jax.Array, K: jax.Array, tau: jax.Array, tau_rise: jax.Array, dt: float) -> jax.Array:
    """One step of a first-order filter from the applied stiffness K toward the schedule's K_target, time
    constant tau [s] while the stiffness falls and tau_rise [s] while it rises (tau = 0: K_target itself),
    acting on √k, so that the damping d = 2√k of each axis changes at a bounded rate.  The schedules follow the
    camera's distances, which arrive in steps at its frame rate; unfiltered, such a step moves K1 x̃ in one cycle
    (franka_ros's impedance example filters its stiffness the same way).  Filtered on k itself, a stiffness rising
    from ≈ 0 would raise √k, and with it the damping force d ẋ, at an unbounded rate: guiding ends with the arm
    still moving at up to 1 m/s and an almost free main task, and the damping switched back on in one cycle
    stepped the torque by 3.5 N m (measured; 1 N m on √k with 30 ms, 0.4 N m with a 0.1 s rise).  Softening, the
    safe direction, stays fast."""
    r, r_target = jnp.sqrt(K + SQRT_EPS), jnp.sqrt(K_target + SQRT_EPS)
    t = jnp.maximum(jnp.where(r_target > r, tau_rise, tau), 0.0)
    return jnp.where(tau > 0, (r + dt / (t + dt) * (r_target - r)) ** 2 - SQRT_EPS, K_target)
