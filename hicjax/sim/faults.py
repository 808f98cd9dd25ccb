"""The faults stage: a real setup's own failures, drawn per rollout and applied where they happen.

A wrist F/T sensor drops packets (its reading frozen at the last one, or zero), saturates at its range, drifts,
and spikes for a cycle; Franka's interface loses torque commands (the robot then holds the last torque it
received, and stops after FRANKA_MISSES_STOP in a row); the camera that tracks the doctor's hands loses frames
or delivers them late (a latency spike) or reports a hand where there is none; the joint torques the external-torque observer reads carry noise and a
bias.  Every rate is 0 by default (``sections.FaultsCfg``): then nothing here changes a rollout.

The schedule of a rollout (``Schedule``) is drawn once from its sensor-noise key (``fault_key``), so the same
scenario with and without faults is a paired comparison: the scenario, the model variation and the sensor noise
are the same draws.  Each windowed fault (``KINDS``) has up to sections.FAULT_EPISODES_MAX episodes, their
number Poisson with the configured rate over the rollout's length, their onsets uniform over its cycles and their
durations uniform in the configured range, rounded to whole cycles (a spike lasts one cycle).  ``step`` gives
the cycle's ``Faults`` signal, which sensing (the F/T reading, the camera, the observer's torque) and the robot
interface (a lost command) apply.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core.sections import FAULT_EPISODES_MAX
from hicjax.core.signals import Context, Faults, Signals

KINDS = ("ft_dropout", "ft_spike", "cmd_burst", "cam_loss", "cam_late", "cam_ghost")  # the windowed faults, Schedule's rows
FRANKA_MISSES_STOP = 20  # consecutive lost command packets after which a Panda stops with
#                          communication_constraints_violation (Polymetis troubleshooting, after Franka's FCI)
_TAG = 2**31 - 7  # fault_key's fold of the noise key: sensing folds it with cycle indices, which never get there


class FaultParams(NamedTuple):
    """Traced fault parameters (sections.FaultsCfg, same names and units): rates [1/min], durations (2,) [s]
    ranges, sizes."""

    ft_dropout_rate: jax.Array
    ft_dropout_duration: jax.Array
    ft_dropout_zero: jax.Array
    ft_range: jax.Array
    ft_drift: jax.Array
    ft_spike_rate: jax.Array
    ft_spike_size: jax.Array
    cmd_miss: jax.Array
    cmd_burst_rate: jax.Array
    cmd_burst_duration: jax.Array
    cam_loss_rate: jax.Array
    cam_loss_duration: jax.Array
    cam_late_rate: jax.Array
    cam_late_duration: jax.Array
    cam_late_extra: jax.Array
    cam_ghost_rate: jax.Array
    cam_ghost_duration: jax.Array
    cam_ghost_distance: jax.Array
    tau_noise: jax.Array
    tau_bias: jax.Array


class Schedule(NamedTuple):
    """One rollout's faults: k0, k1 (len(KINDS), FAULT_EPISODES_MAX) int32 each episode's window of control cycles
    [k0, k1), at least one cycle (k1 = k0 for an episode that is not drawn; counted in whole cycles, as the
    camera's timing is, so that no float rounding moves a window by a cycle); zero (FAULT_EPISODES_MAX,) bool,
    the F/T dropout reads zero (else the last reading); spike (FAULT_EPISODES_MAX, 3) each spike's force [N] in
    the F/T frame; drift (3,) the F/T force bias's rate [N/s]; tau_bias (7,) the observer's torque bias [N m]."""

    k0: jax.Array
    k1: jax.Array
    zero: jax.Array
    spike: jax.Array
    drift: jax.Array
    tau_bias: jax.Array


def fault_key(key: jax.Array) -> jax.Array:
    """The faults' own key from a rollout's sensor-noise key; its two halves (``split``) draw the schedule and
    the per-cycle faults, so that no draw of one reuses the bits of the other."""
    return jax.random.fold_in(key, _TAG)


def _unit(key: jax.Array, shape: tuple) -> jax.Array:
    v = jax.random.normal(key, shape + (3,))
    return v / jnp.linalg.norm(v, axis=-1, keepdims=True)


def draw(key: jax.Array, fp: FaultParams, horizon: float, dt: float) -> Schedule:
    """The schedule of a rollout of ``horizon`` [s] at control period ``dt`` [s] (``Schedule``)."""
    n, cycles = FAULT_EPISODES_MAX, int(round(horizon / dt))
    k = jax.random.split(key, 3 * len(KINDS) + 4)
    spans = {"ft_dropout": fp.ft_dropout_duration, "ft_spike": jnp.stack([dt, dt]),
             "cmd_burst": fp.cmd_burst_duration, "cam_loss": fp.cam_loss_duration,
             "cam_late": fp.cam_late_duration, "cam_ghost": fp.cam_ghost_duration}
    k0, k1 = [], []
    for i, name in enumerate(KINDS):
        count = jax.random.poisson(k[3 * i], getattr(fp, f"{name}_rate") * horizon / 60.0)
        on = jnp.arange(n) < count
        start = jax.random.randint(k[3 * i + 1], (n,), 0, cycles, dtype=jnp.int32)
        lo, hi = spans[name][0], spans[name][1]
        dur = lo + (hi - lo) * jax.random.uniform(k[3 * i + 2], (n,))
        k0.append(start)
        k1.append(start + jnp.where(on, jnp.maximum(jnp.round(dur / dt).astype(jnp.int32), 1), 0))
    return Schedule(k0=jnp.stack(k0), k1=jnp.stack(k1),
                    zero=jax.random.uniform(k[-4], (n,)) < fp.ft_dropout_zero,
                    spike=fp.ft_spike_size * _unit(k[-3], (n,)),
                    drift=fp.ft_drift / 60.0 * _unit(k[-2], ()),
                    tau_bias=fp.tau_bias * jax.random.normal(k[-1], (7,)))


def active(s: Schedule, k: jax.Array, name: str) -> tuple[jax.Array, jax.Array]:
    """(whether an episode of ``name`` is on at control cycle k, (FAULT_EPISODES_MAX,) which ones)."""
    i = KINDS.index(name)
    on = (s.k0[i] <= k) & (k < s.k1[i])
    return jnp.any(on), on


def init(ctx: Context, sp, sig: Signals) -> tuple[Schedule, Signals]:
    """Draws the rollout's schedule; no fault before the first cycle."""
    s = draw(jax.random.split(fault_key(sig.key))[0], sp.faults, ctx.rs.steps * ctx.dt, ctx.dt)
    return s, sig._replace(fault=_signal(s, sp.faults, sig.key, jnp.int32(-1), jnp.asarray(0.0)))


def _signal(s: Schedule, fp: FaultParams, key: jax.Array, k: jax.Array, t: jax.Array) -> Faults:
    """The faults at control cycle k, time t [s] (k = −1: before the first cycle, none but the bias)."""
    dropout, which = active(s, k, "ft_dropout")
    spike, spikes = active(s, k, "ft_spike")
    burst, _ = active(s, k, "cmd_burst")
    per_cycle = jax.random.split(fault_key(key))[1]
    k_miss, k_tau = jax.random.split(jax.random.fold_in(per_cycle, jnp.maximum(k, 0)))
    lost = burst | (jax.random.uniform(k_miss) < fp.cmd_miss)
    return Faults(ft_dropout=dropout, ft_zero=jnp.any(which & s.zero),
                  ft_bias=jnp.concatenate([s.drift * t, jnp.zeros(3)])
                  + jnp.concatenate([jnp.sum(jnp.where(spikes[:, None], s.spike, 0.0), axis=0), jnp.zeros(3)]),
                  ft_spike=spike, cmd_lost=lost & (k >= 0), cam_loss=active(s, k, "cam_loss")[0],
                  cam_late=active(s, k, "cam_late")[0],                  cam_ghost=active(s, k, "cam_ghost")[0],
                  tau_offset=s.tau_bias + fp.tau_noise * jax.random.normal(k_tau, (7,)))


def step(ctx: Context, s: Schedule, sp, sig: Signals) -> tuple[Schedule, Signals]:
    """The cycle's faults (``Faults``) at its time."""
    return s, sig._replace(fault=_signal(s, sp.faults, sig.key, sig.k, sig.t))


def ft_faulty(w: jax.Array, held: jax.Array, f: Faults, ft_range: jax.Array) -> jax.Array:
    """The F/T reading (6,) [N, N m] the driver delivers: the sensor's reading ``w`` with the bias and spikes
    added, each force axis saturated at ± ``ft_range`` (none when 0), and during a dropout the last delivered
    reading ``held`` (6,) or zero."""
    w = w + f.ft_bias
    sat = jnp.clip(w[:3], -ft_range, ft_range)
    w = jnp.where(ft_range > 0, jnp.concatenate([sat, w[3:]]), w)
    return jnp.where(f.ft_dropout, jnp.where(f.ft_zero, jnp.zeros_like(w), held), w)
