"""Energy tank for the time-varying stiffness (in the spirit of Michel et al. 2022) and the passivity measure.

The tank stage: state ``TankState`` (energy, the stiffness applied).  Inputs per cycle: the stiffness targets,
the errors x̃1, x̃2, the damping power of the last cycle.  Outputs: the new state (the stiffness the law uses).

Raising a stiffness K at a nonzero error x̃ stores ½ x̃ᵀ ΔK x̃ in the virtual spring without any power
entering through the ports: that energy is not passive.  The tank pays for it, and takes back what a
stiffness decrease releases from the spring (without that refund, schedules that fluctuate with sensor
noise drain the tank: measured, 0.3-0.5 J/s while scanning).  It is also refilled by a fraction σ of the
power the controller's damping dissipates, is bounded above by T_max, and never goes below T_min: when it
cannot pay for a stiffness rise, the rise is scaled down (frozen at the floor).  Decreases are always
allowed.

Independently of the tank, the passivity of a rollout is measured with the storage
H = ½ q̇ᵀ M q̇ + ½ x̃1ᵀ K1 x̃1 + ½ K2 x̃2² (+ tank energy when the tank is on) and the port power q̇ᵀ τ_e:
    passivity measure = max_t [H(t) − H(0) − ∫₀ᵗ q̇ᵀ τ_e dt]   (≤ 0 for a passive rollout; in J).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp


class TankParams(NamedTuple):
    """Traced tank parameters.

    Attributes:
      enabled: () 1 → stiffness rises are limited by the tank, 0 → not (the tank is still book-kept).
      T0: () initial energy [J].  T_max: () upper bound [J].  T_min: () floor [J].
      sigma: () fraction of the dissipated power that refills the tank.
    """

    enabled: jax.Array
    T0: jax.Array
    T_max: jax.Array
    T_min: jax.Array
    sigma: jax.Array


class TankState(NamedTuple):
    """energy: () [J]; K1: (6,), K2: () the stiffness actually applied (may lag the schedule)."""

    energy: jax.Array
    K1: jax.Array
    K2: jax.Array


def init(tp: TankParams, K1: jax.Array, K2: jax.Array) -> TankState:
    return TankState(energy=jnp.asarray(tp.T0, K1.dtype), K1=K1, K2=K2)


def step(state: TankState, tp: TankParams, K1_target: jax.Array, K2_target: jax.Array, x1_err: jax.Array,
         x2_err: jax.Array, p_diss: jax.Array, dt: float) -> tuple[TankState, jax.Array]:
    """Applies the stiffness schedule through the tank.

    Args:
      K1_target (6,), K2_target (): the schedule's stiffness this cycle.  x1_err (6,), x2_err (): errors.
      p_diss: () power dissipated by the controller's damping [W] (≥ 0).  dt: cycle [s].
    Returns:
      (new state, net energy the stiffness change put into the springs this cycle [J], after throttling).
    """
    dK1, dK2 = K1_target - state.K1, K2_target - state.K2
    rise1, rise2 = jnp.maximum(dK1, 0.0), jnp.maximum(dK2, 0.0)
    demand = 0.5 * (jnp.sum(rise1 * x1_err**2) + rise2 * x2_err**2)  # [J]
    available = jnp.maximum(state.energy - tp.T_min, 0.0)
    # fraction of the rise the tank can pay for (1 when there is no demand)
    alpha_tank = jnp.where(demand > available, available / jnp.where(demand > 0, demand, 1.0), 1.0)
    alpha = 1.0 - tp.enabled * (1.0 - alpha_tank)
    K1 = state.K1 + jnp.minimum(dK1, 0.0) + alpha * rise1
    K2 = state.K2 + jnp.minimum(dK2, 0.0) + alpha * rise2
    released = 0.5 * (jnp.sum(jnp.minimum(dK1, 0.0) * x1_err**2) + jnp.minimum(dK2, 0.0) * x2_err**2)  # ≤ 0
    injected = alpha * demand + released
    energy = jnp.minimum(state.energy - injected + tp.sigma * jnp.maximum(p_diss, 0.0) * dt, tp.T_max)
    return TankState(energy=energy, K1=K1, K2=K2), injected


def storage(qd: jax.Array, M: jax.Array, K1: jax.Array, x1_err: jax.Array, K2: jax.Array, x2_err: jax.Array,
            tank_energy: jax.Array, tank_on: jax.Array) -> jax.Array:
    """H [J]: kinetic energy, the two virtual springs and (when on) the tank."""
    return 0.5 * qd @ M @ qd + 0.5 * jnp.sum(K1 * x1_err**2) + 0.5 * K2 * x2_err**2 + tank_on * tank_energy


def passivity_measure(H: jax.Array, E_port: jax.Array) -> jax.Array:
    """max_t [H(t) − H(0) − (E_port(t) − E_port(0))] [J] from samples (T,) of the storage H and of the
    energy supplied through the ports so far, E_port(t) = ∫₀ᵗ q̇ᵀτ_e dt (integrated every cycle)."""
    return jnp.max(H - H[0] - (E_port - E_port[0]))
