"""Smooth 0 → 1 profiles on u ∈ [0, 1] (clipped outside), shared by the humans' motions, the tank's fade and
the modes' min-jerk blends."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def smoothstep(u: jax.Array) -> jax.Array:
    """3u² − 2u³ (C¹: zero slope at both ends)."""
    u = jnp.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def min_jerk(u: jax.Array) -> jax.Array:
    """10u³ − 15u⁴ + 6u⁵ (C²: zero slope and curvature at both ends), the min-jerk profile."""
    u = jnp.clip(u, 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u**2)


def min_jerk_timed(t: jax.Array, T: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(s, ṡ [1/s], s̈ [1/s²]) of the min-jerk profile over a duration T [s] at time t (clipped to [0, T]): the
    peak of ṡ is 1.875 / T, at t = T/2."""
    u = jnp.clip(t / T, 0.0, 1.0)
    return min_jerk(u), 30.0 * u**2 * (1.0 - u) ** 2 / T, 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / T**2
