"""The robot-interface stage: what Franka's control interface does with the law's torque command before the
motors get it, and what it would refuse.

State: ``RobotState`` (the last torque sent and the law's last raw command).  Input per cycle: the law's raw
command τ_raw (7,) (``Signals.tau_raw``).  Output (``Signals.sent``, a ``Sent``): the torque sent to the
motors — rate-limited per 1 ms cycle to |Δτ| ≤ τ̇_max dt as libfranka's ``limitRate`` does (kMaxTorqueRate =
1000 − 1e-3 N m/s; rate_limiting.h), then saturated at the joints' torque limits — and the raw command's own
rate |τ_raw(k) − τ_raw(k−1)|/dt per joint: above 1000 N m/s a real Panda without the limiter stops with
``controller_torque_discontinuity`` (Franka Control Interface documentation), which the metrics report as a ``would_stop`` event.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.linalg import fold
from hicjax.signals import Context, Signals

TAU_RATE_STOP = 1000.0  # [N m/s] a commanded torque rate above this stops a real Panda (per joint, 1 ms difference)


class RobotParams(NamedTuple):
    """rate_limit: () 1 → the rate limiter is on, 0 → off.  tau_rate_max: () [N m/s]."""

    rate_limit: jax.Array
    tau_rate_max: jax.Array


class RobotState(NamedTuple):
    """tau: (7,) the torque sent last cycle [N m]; tau_raw: (7,) the law's raw command last cycle [N m]."""

    tau: jax.Array
    tau_raw: jax.Array


class Sent(NamedTuple):
    """tau: (7,) sent to the motors [N m]; raw_rate: (7,) |Δτ_raw| / dt [N m/s]; saturation: () largest
    excess of the command over a torque limit [N m] (0 when none saturates); jump: () the largest change of the
    sent torque since the last cycle, max |τ_k − τ_k−1| [N m]."""

    tau: jax.Array
    raw_rate: jax.Array
    saturation: jax.Array
    jump: jax.Array


def init(ctx: Context, sp, sig: Signals) -> tuple[RobotState, Signals]:
    """Before the first cycle the robot holds gravity compensation."""
    g = sig.dec.kin.g
    return RobotState(tau=g, tau_raw=g), sig


def step(ctx: Context, state: RobotState, sp, sig: Signals) -> tuple[RobotState, Signals]:
    """What the interface sends for the cycle's command (``limit``)."""
    state, sent = limit(state, sig.tau_raw, sp.robot, ctx.tau_max, ctx.dt)
    return state, sig._replace(sent=sent)


def saturate(cmd: jax.Array, tau_max: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(the command (7,) clipped to the torque limits ±tau_max (7,) [N m], the largest excess over a limit ()
    [N m], 0 when none saturates)."""
    return jnp.clip(cmd, -tau_max, tau_max), fold(jnp.maximum, jnp.maximum(jnp.abs(cmd) - tau_max, 0.0))


def limit(state: RobotState, tau_raw: jax.Array, rp: RobotParams, tau_max: jax.Array, dt: float
          ) -> tuple[RobotState, Sent]:
    """The torque sent for the law's raw command ``tau_raw`` (7,); ``tau_max`` (7,) [N m], dt [s]."""
    step_max = rp.tau_rate_max * dt
    limited = state.tau + jnp.clip(tau_raw - state.tau, -step_max, step_max)
    cmd = rp.rate_limit * limited + (1.0 - rp.rate_limit) * tau_raw
    tau, saturation = saturate(cmd, tau_max)
    sent = Sent(tau=tau, raw_rate=jnp.abs(tau_raw - state.tau_raw) / dt, saturation=saturation,
                jump=fold(jnp.maximum, jnp.abs(tau - state.tau)))
    return RobotState(tau=tau, tau_raw=tau_raw), sent
