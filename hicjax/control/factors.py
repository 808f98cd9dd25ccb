"""Human-intention weighting factors (paper §IV-B).

The factors stage: no state.  Inputs per cycle: the sensed distances d_h, d_b, d_p, the force ᴱf_z, τ_e and
the F/T wrench (``Signals.y``).  Output: the five factors (``Signals.fa``), from which the stiffness stage
(``stiffness``) schedules K1, K2 and Algorithm 1 (``modes``) picks the mode.

Every function is smooth and differentiable in its inputs, in every threshold and in the exponent p of the
basic function (and its per-factor multiples), including at s = 0 and for very large s.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core.linalg import mm, safe_norm
from hicjax.core.signals import Context, Factors, Signals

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
      f_lead: () [s] the force-rate lead: a_f reads ᴱf_z + f_lead ᴱḟ_z (``factors``); 0: ᴱf_z alone.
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
    f_lead: jax.Array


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


def factors(d_h, d_b, d_p, f_z, f_rate, tau_e, J1, F_1e, fp: FactorParams) -> Factors:
    """All five factors from the sensed quantities; f_rate: () ᴱḟ_z [N/s], which a_f leads by f_lead.

    The lead is a phase advance in the loop a_f closes through the stiffness and the tissue: on a stiff neck
    the force follows K1z almost one to one, and without it the press oscillates (docs/results.md); it also
    softens on a sneeze's rise before the force itself arrives (``sensing`` filters the derivative)."""
    return Factors(a_h=a_h(d_h, fp), a_p=a_p(d_p, fp), a_f=a_f(f_z + fp.f_lead * f_rate, fp),
                   a_n=a_n(tau_e, J1, F_1e, fp), a_b=a_b(d_b, fp))


def step(ctx: Context, state: None, sp, sig: Signals) -> tuple[None, Signals]:
    """The factors of the cycle's measurements."""
    y = sig.y
    return state, sig._replace(fa=factors(y.d_h, y.d_b, y.d_p, y.f_E[2], y.f_rate, y.tau_e, sig.dec.kin.J1, y.F_1e, sp.factors))


def init(ctx: Context, sp, sig: Signals) -> tuple[None, Signals]:
    """The factors of the measurements before the first cycle."""
    return step(ctx, None, sp, sig)


class Thresholds(NamedTuple):
    """Mode thresholds of Algorithm 1 (traced).  eps is a position error [m]."""

    a_ht: jax.Array
    a_pt: jax.Array
    a_ft: jax.Array
    a_nt: jax.Array
    a_bt: jax.Array
    eps: jax.Array


def factor_params(cfg) -> FactorParams:
    """The factor parameters of a config ``cfg`` as arrays."""
    return FactorParams(**{k: jnp.asarray(getattr(cfg.factors, k), float) for k in FactorParams._fields})
