"""The tuning objective: a rollout's normalized terms (``TERM_DOCS``), each its metric over a tolerance, and the
hard-limit events the selection counts (``EVENTS``).  The spec that weighs them: ``tunespec``; the estimators of
its gradient: ``engines``."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hicjax.control import modes
from hicjax.control.robot import TAU_RATE_STOP
from hicjax.cycle.rollout import Trajectory
from hicjax.study import metrics

# The objective's terms, each the metric over its tolerance (1 = at the tolerance): (kind, definition).
# "hard": a limit the real system enforces (a penalty here; the selection also counts its events, EVENTS);
# "report": shown beside the others, weight 0 unless a spec gives it one.
FORCE_TOL = 2.0  # [N] scan-force error
LEAK_TOL = 0.005  # [m] null-space leakage into the main task
GUIDE_TOL = 10.0  # [N] hand–probe force while guiding
JOINT_TOL = 0.01  # [rad] joint-range excursion (the failure threshold)
TERM_DOCS = {
    "force_err": ("quality", f"mean ((f − f*) / {FORCE_TOL:g} N)² of the measured ᴱf_z over every scanning cycle "
                             "(after `settle`)"),
    "over_force": ("hard", "the patient's force limit on the probe–neck contact force: soft time above it [s] / 0.1 s "
                           "+ soft-max excess of the windows' peaks over it [N] / 1 N"),
    "would_stop": ("hard", f"soft count of windows whose raw torque rate exceeds Franka's {TAU_RATE_STOP:g} N m/s"),
    "joint_limit": ("hard", f"soft-max of the joint-range excursion / {JOINT_TOL:g} rad"),
    "rate_margin": ("quality", f"soft-max of the raw torque rate / {TAU_RATE_STOP:g} N m/s (1 = at the stop rate)"),
    "link_force": ("quality", f"soft-max of the doctor–link force / the ISO/TS 15066 hand limit "
                              f"{metrics.ISO_TS_15066_N['hand']:g} N"),
    "guiding_effort": ("quality", f"mean hand–probe force while guiding / {GUIDE_TOL:g} N"),
    "null_leakage": ("quality", f"mean leak (TCP error beyond the compliant yield to the main-task part of the "
                                f"external wrench, the yield of an axis the schedules soften fading out: "
                                f"rollout.leak) over every cycle of the doctor's scheduled approach and touch (a "
                                f"window no mode switch moves) / {LEAK_TOL * 1e3:g} mm"),
    "incomplete": ("quality", "1 − t_p(end)/T: the part of the scan path not scanned"),
    "reading_over": ("report", "time with the F/T reading above the force limit while the neck's contact force is "
                               "not (a push on the probe the sensor reads) / 0.1 s; reported, weight 0 by default"),
}
TERMS = tuple(TERM_DOCS)
DEFAULT_WEIGHTS = {"force_err": 1.0, "over_force": 10.0, "would_stop": 10.0, "joint_limit": 10.0, "rate_margin": 0.1,
                   "link_force": 1.0, "guiding_effort": 1.0, "null_leakage": 1.0, "incomplete": 1.0,
                   "reading_over": 0.0}
EVENTS = ("ev_force", "ev_stop", "ev_joint", "ev_nonfinite")  # per rollout: a hard limit crossed (0/1); ev_stop:
#                                                               any stop cause, the collision reflex included (since 2026-12-24)


def _soft_max(x, beta):
    """(1/β) log mean exp(β x): a smooth maximum, ≤ max(x), → max(x) as β grows."""
    return (jax.nn.logsumexp(beta * x) - jnp.log(x.size)) / beta


def objective_terms(tr: Trajectory, *, target_force, force_limit, scan_T, win, settle=0.0) -> dict:
    """The terms of TERM_DOCS for one rollout (Trajectory fields (T, ...), windows of ``win`` [s]), each a
    scalar, and the hard-limit events (EVENTS, 0/1), read from the record's every-cycle fields (masked sums,
    counts and peaks: the same for any run.stride, as the metrics are).  The masks carry no gradient; the values
    inside them do.  Windows before ``settle`` [s] are left out of the scanning terms."""
    mode = tr.mode
    late = tr.t >= settle  # windows after the settling time
    n_scan = jnp.sum(jnp.where(late, tr.mode_cycles[:, modes.SCANNING], 0))
    f_sum, f_sq = jnp.sum(jnp.where(late, tr.scan_f, 0.0)), jnp.sum(jnp.where(late, tr.scan_f_sq, 0.0))
    raw = jnp.max(tr.raw_rate_peak, axis=-1)
    f_peak = tr.neck_f_peak
    cycle_s = win / jnp.maximum(jnp.sum(tr.mode_cycles[0]), 1)  # [s] one control cycle
    terms = {
        "force_err": (f_sq - 2.0 * target_force * f_sum + n_scan * target_force**2)
                     / (jnp.maximum(n_scan, 1) * FORCE_TOL**2),
        "over_force": win * jnp.sum(jax.nn.sigmoid((f_peak - force_limit) / 0.5)) / 0.1
                      + jax.nn.softplus(_soft_max(f_peak, 1.0) - force_limit),
        "would_stop": jnp.sum(jax.nn.sigmoid((raw - TAU_RATE_STOP) / 50.0)),
        "joint_limit": _soft_max(tr.q_excursion_peak, 1.0 / JOINT_TOL) / JOINT_TOL,
        "rate_margin": _soft_max(raw, 0.1) / TAU_RATE_STOP,
        "link_force": _soft_max(tr.link_force_peak, 1.0) / metrics.ISO_TS_15066_N["hand"],
        "guiding_effort": jnp.sum(tr.guide_f) / jnp.maximum(jnp.sum(tr.mode_cycles[:, modes.GUIDING]), 1) / GUIDE_TOL,
        "null_leakage": jnp.sum(tr.doctor_leak) / jnp.maximum(jnp.sum(tr.doctor_cycles), 1) / LEAK_TOL,
        "incomplete": 1.0 - tr.t_p[-1] / scan_T,
        "reading_over": cycle_s * jnp.sum(tr.reading_over_cycles) / 0.1,
    }
    events = {"ev_force": jnp.any(tr.neck_over_cycles > 0), "ev_stop": jnp.any(tr.would_stop_cycles > 0),
              "ev_joint": jnp.any(tr.limit), "ev_nonfinite": jnp.any(tr.nonfinite)}
    return terms, {k: v.astype(float) for k, v in events.items()}
