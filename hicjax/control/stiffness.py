"""The stiffness stage: the schedules K1 (6,), K2 () of paper §IV-B from the five factors, the hard-switching
and per-mode-impedance baselines, and the √k filter through which the applied stiffness follows them.

No state.  Inputs per cycle: the factors (``Signals.fa``) and the mode (``Signals.mode``).  Outputs: the targets
``Signals.K1_target``, ``K2_target``; the tank stage (``tank.apply``) moves the applied stiffness — its state —
toward them through ``filtered`` and pays for the rises.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core.signals import Context, Factors, Signals
from hicjax.control.factors import FactorParams, Thresholds, a_f


def switched(f: Factors, th: Thresholds, hard_switch: jax.Array) -> Factors:
    """The factors the stiffness schedule uses: the smooth ones (hard_switch = 0) or steps at the thresholds
    (hard_switch = 1: the hard-switching baseline the paper argues against)."""
    step = lambda a, t: jnp.where(a >= t, 1.0, 0.0)
    mix = lambda a, t: (1.0 - hard_switch) * a + hard_switch * step(a, t)
    return Factors(a_h=mix(f.a_h, th.a_ht), a_p=mix(f.a_p, th.a_pt), a_f=mix(f.a_f, th.a_ft),
                   a_n=mix(f.a_n, th.a_nt), a_b=mix(f.a_b, th.a_bt))


def schedule(f: Factors, K1g: jax.Array, K2g: jax.Array, paper_law: jax.Array, an_compliance: jax.Array = 1.0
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
    K2_scale: (6 modes,) multiples of K1g, K2g; scan: (6 modes,) 1 for the modes that press on the neck, whose K1
    is further scaled by 1 − a_f(f_scan) on every axis; f_scan: () [N] the scan's target force (``mode_table``)."""

    weight: jax.Array
    K1_scale: jax.Array
    K2_scale: jax.Array
    scan: jax.Array
    f_scan: jax.Array


def mode_table() -> tuple[list, list, list]:
    """(K1 scales (6, 6), K2 scales (6,), scan (6,)) per mode, in modes.MODE_NAMES order: waiting and recovery
    stiff; scanning, avoiding and contacting stiff and scaled by the pressing modes' 1 − a_f(f_scan), the scale the
    default law settles at on the target force (on all six axes, as the default law's (1 − a_f) K1g), so both
    laws scan alike; guiding free; contacting's null space free."""
    stiff, free = [1.0] * 6, [0.0] * 6
    return [stiff, stiff, stiff, free, stiff, stiff], [1.0, 1.0, 1.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0, 1.0, 1.0]


def mode_stiffness(mode: jax.Array, pm: PerMode, K1g: jax.Array, K2g: jax.Array, fp: FactorParams
                   ) -> tuple[jax.Array, jax.Array]:
    """K1 (6,), K2 () of the per-mode impedance for the mode (int32), its pressing modes scaled by
    1 − a_f(f_scan) with the rollout's own factor parameters ``fp`` (a tuned f_0 or a_f exponent moves it)."""
    soft = 1.0 - pm.scan[mode] * a_f(pm.f_scan, fp)
    return soft * pm.K1_scale[mode] * K1g, pm.K2_scale[mode] * K2g


SQRT_EPS = 1e-6  # [N/m] keeps √(k + ε) differentiable at k = 0 (a free axis)


def root(K: jax.Array) -> jax.Array:
    """√(K + ε): the square root of a stiffness that the damping rule and the √k filter take, with a finite
    derivative 1/(2√ε) at K = 0 (a free axis, e.g. while guiding) instead of √'s infinite one."""
    return jnp.sqrt(K + SQRT_EPS)


def filtered(K_target: jax.Array, K: jax.Array, T_fall: jax.Array, T_rise: jax.Array, dt: float) -> jax.Array:
    """One step of a first-order filter from the applied stiffness K toward the schedule's K_target, time
    constant T_fall [s] while the stiffness falls and T_rise [s] while it rises (T_fall = 0: K_target itself),
    acting on √k, so that the damping d = 2√k of each axis changes at a bounded rate.  The schedules follow the
    camera's distances, which arrive in steps at its frame rate; unfiltered, such a step moves K1 x̃ in one cycle
    (franka_ros's impedance example filters its stiffness the same way).  Filtered on k itself, a stiffness rising
    from ≈ 0 would raise √k, and with it the damping force d ẋ, at an unbounded rate: guiding ends with the arm
    still moving at up to 1 m/s and an almost free main task, and the damping switched back on in one cycle
    stepped the torque by 3.5 N m (measured; 1 N m on √k with 30 ms, 0.4 N m with a 0.1 s rise).  Softening, the
    safe direction, stays fast."""
    r, r_target = root(K), root(K_target)
    T = jnp.maximum(jnp.where(r_target > r, T_rise, T_fall), 0.0)
    return jnp.where(T_fall > 0, (r + dt / (T + dt) * (r_target - r)) ** 2 - SQRT_EPS, K_target)


def step(ctx: Context, state: None, sp, sig: Signals) -> tuple[None, Signals]:
    """The schedules' targets of the cycle: the factor schedules (smooth or switched) blended with the mode's
    fixed impedance by ``per_mode.weight``."""
    c = sp.controller
    K1, K2 = schedule(switched(sig.fa, sp.thresholds, sp.hard_switch), c.K1g, c.K2g, sp.paper_law,
                      sp.an_compliance)
    K1_m, K2_m = mode_stiffness(sig.mode, sp.per_mode, c.K1g, c.K2g, sp.factors)
    w = sp.per_mode.weight
    return state, sig._replace(K1_target=(1 - w) * K1 + w * K1_m, K2_target=(1 - w) * K2 + w * K2_m)


def init(ctx: Context, sp, sig: Signals) -> tuple[None, Signals]:
    """The targets before the first cycle."""
    return step(ctx, None, sp, sig)


DESIGN_KNEE = 0.75  # the design depth is exact up to this fraction of its bound (depth_bound)


def depth_bound(neck_k: float, K1z, force_limit: float):
    """f_max (1/k_neck + 1/K1z) [m]: the path depth at which the main task at its full stiffness K1z [N/m]
    (a_f = 0: the probe just back on the neck after losing contact) settles against the neck's spring k_neck
    [N/m] at the patient's force limit f_max [N]."""
    return force_limit * (1.0 / neck_k + 1.0 / K1z)


def design_depth(f, neck_k: float, fp: FactorParams, K1z, force_limit: float):
    """Depth [m] of the scan path below the neck surface at which the default stiffness law settles at the
    force f [N]: f = (1 − a_f(f)) K1z (δ − f/k_neck)  ⇒  δ = f/k_neck + f / ((1 − a_f(f)) K1z).  Traced in the
    factor parameters and K1z [N/m] (the rollout applies it to each candidate's own gains, so the target does
    not favour the defaults).

    Bounded: a candidate whose a_f nearly vanishes the stiffness at the target force (a low f_0, a steep
    exponent) would put the path metres inside the patient, and on a loss of contact the arm would drive
    there.  δ is exact up to the knee h = DESIGN_KNEE · B of B = ``depth_bound`` and above it approaches B
    smoothly (C¹: δ' = B − (B − h)² / (δ − 2h + B)), so the full-stiffness equilibrium never exceeds the force
    limit; such a candidate then presses less than f, which the objective's force term sees.  The defaults
    (18.9 mm against a knee of 25 mm at k_neck = 1000 N/m) are unchanged."""
    raw = f / neck_k + f / ((1.0 - a_f(jnp.asarray(f, float), fp)) * K1z)
    B = depth_bound(neck_k, K1z, force_limit)
    h = DESIGN_KNEE * B
    over = raw > h
    x = jnp.where(over, raw, h)  # the capped branch's derivative stays finite where it is not taken
    return jnp.where(over, B - (B - h) ** 2 / (x - 2.0 * h + B), raw)
