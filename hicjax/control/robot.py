"""The robot-interface stage: what Franka's control interface does with the law's torque command before the
motors get it, and what it would refuse.

State: ``RobotState`` (the last torque sent, the last user command sent and the law's last raw one).  Input per
cycle: the law's raw command τ_raw (7,) (``Signals.tau_raw``) and the gravity torque g(q) of the robot's own
model.  A Franka user sends the torque without gravity, τ_d = τ_raw − g (the robot adds its gravity compensation
itself), and that is the command libfranka's ``limitRate`` and the robot's discontinuity check act on.  Output
(``Signals.sent``, a ``Sent``): the torque on the motors, g + τ_d with τ_d rate-limited per 1 ms cycle to
|Δτ_d| ≤ τ̇_max dt as ``limitRate`` does (kMaxTorqueRate = 1000 − 1e-3 N m/s; rate_limiting.h), saturated at the
joints' torque limits; and the raw user command's own rate |τ_d,raw(k) − τ_d,raw(k−1)|/dt per joint: above
1000 N m/s a real Panda without the limiter stops with ``controller_torque_discontinuity`` (Franka Control
Interface documentation), which the metrics report as a ``would_stop`` event.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core.linalg import fold
from hicjax.core.signals import Context, Sent, Signals

TAU_RATE_STOP = 1000.0  # [N m/s] a commanded torque rate above this stops a real Panda (per joint, 1 ms difference)


class RobotParams(NamedTuple):
    """rate_limit: () 1 → the rate limiter is on, 0 → off.  tau_rate_max: () [N m/s].  What the record counts
    against (recorded, not enforced): dq_max: (7,) joint velocity limits [rad/s]; reflex_tau: (7,) the
    collision reflex's thresholds on the estimated external joint torque [N m]; reflex_force: () its threshold on
    each base-frame component of the estimated external Cartesian force [N] (a reflex counts as a stop:
    ``rollout._stop_causes``)."""

    rate_limit: jax.Array
    tau_rate_max: jax.Array
    dq_max: jax.Array
    reflex_tau: jax.Array
    reflex_force: jax.Array


class RobotState(NamedTuple):
    """tau: (7,) the torque on the motors last cycle [N m]; tau_d: (7,) the user command sent last cycle (without
    gravity) [N m]; tau_d_raw: (7,) the law's raw command without gravity last cycle [N m] (all three the last
    that reached the robot); misses: () int32 the consecutive cycles whose command was lost until now."""

    tau: jax.Array
    tau_d: jax.Array
    tau_d_raw: jax.Array
    misses: jax.Array


def init(ctx: Context, sp, sig: Signals) -> tuple[RobotState, Signals]:
    """Before the first cycle the robot holds gravity compensation (the user command is 0)."""
    g = sig.dec.kin.g
    return RobotState(tau=g, tau_d=jnp.zeros_like(g), tau_d_raw=jnp.zeros_like(g), misses=jnp.int32(0)), sig


def step(ctx: Context, state: RobotState, sp, sig: Signals) -> tuple[RobotState, Signals]:
    """What the interface sends for the cycle's command (``limit``), gravity from the law's model.  A command
    lost on its way (``sig.fault.cmd_lost``) never reaches the robot, which holds the last user command it
    received (zero-order hold over the cycle) and adds its own gravity compensation at the current pose; the
    next one that arrives is rate-checked against the last that did."""
    g = sig.dec.kin.g
    new, sent = limit(state, sig.tau_raw, g, sp.robot, ctx.tau_max, ctx.dt)
    lost = sig.fault.cmd_lost
    misses = jnp.where(lost, state.misses + 1, 0)
    tau_held, sat_held = saturate(g + state.tau_d, ctx.tau_max)
    held = Sent(tau=tau_held, raw_rate=jnp.zeros_like(sent.raw_rate), saturation=sat_held,
                jump=jnp.zeros_like(sent.jump), misses=misses)
    sent = jax.tree_util.tree_map(lambda a, b: jnp.where(lost, a, b), held, sent._replace(misses=misses))
    new = jax.tree_util.tree_map(lambda a, b: jnp.where(lost, a, b), state._replace(tau=tau_held, misses=misses),
                                 new._replace(misses=misses))
    return new, sig._replace(sent=sent)


def saturate(cmd: jax.Array, tau_max: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(the command (7,) clipped to the torque limits ±tau_max (7,) [N m], the largest excess over a limit ()
    [N m], 0 when none saturates)."""
    return jnp.clip(cmd, -tau_max, tau_max), fold(jnp.maximum, jnp.maximum(jnp.abs(cmd) - tau_max, 0.0))


def limit(state: RobotState, tau_raw: jax.Array, g: jax.Array, rp: RobotParams, tau_max: jax.Array, dt: float
          ) -> tuple[RobotState, Sent]:
    """The motor torque for the law's raw command ``tau_raw`` (7,) with gravity g (7,) in it: the user command
    τ_d = τ_raw − g rate-limited (libfranka's limitRate acts on τ_d), gravity added back, saturated;
    ``tau_max`` (7,) [N m], dt [s]."""
    step_max = rp.tau_rate_max * dt
    tau_d_raw = tau_raw - g
    limited = state.tau_d + jnp.clip(tau_d_raw - state.tau_d, -step_max, step_max)
    tau_d = rp.rate_limit * limited + (1.0 - rp.rate_limit) * tau_d_raw
    tau, saturation = saturate(g + tau_d, tau_max)
    sent = Sent(tau=tau, raw_rate=jnp.abs(tau_d_raw - state.tau_d_raw) / dt, saturation=saturation,
                jump=fold(jnp.maximum, jnp.abs(tau_d - state.tau_d)), misses=jnp.zeros_like(state.misses))
    return RobotState(tau=tau, tau_d=tau_d, tau_d_raw=tau_d_raw, misses=state.misses), sent
