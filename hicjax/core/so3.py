"""Rotations: the exponential and logarithm maps of SO(3), written to be differentiable at the identity."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hicjax.core.linalg import fold, mm


def hat(w: jax.Array) -> jax.Array:
    """Skew matrix (3, 3) of w (3,): hat(w) @ v = w × v."""
    return jnp.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]], dtype=w.dtype)


def exp(w: jax.Array) -> jax.Array:
    """Rotation matrix (3, 3) of the rotation vector w (3,) [rad] (Rodrigues)."""
    theta2 = fold(jnp.add, w**2)
    safe = jnp.where(theta2 < 1e-12, 1.0, theta2)
    theta = jnp.sqrt(safe)
    a = jnp.where(theta2 < 1e-12, 1.0 - theta2 / 6.0, jnp.sin(theta) / theta)
    b = jnp.where(theta2 < 1e-12, 0.5 - theta2 / 24.0, (1.0 - jnp.cos(theta)) / safe)
    K = hat(w)
    return jnp.eye(3, dtype=w.dtype) + a * K + b * mm(K, K)


def log(R: jax.Array) -> jax.Array:
    """Rotation vector (3,) of a rotation matrix (3, 3), for angles below π."""
    c = jnp.clip(0.5 * ((R[0, 0] + R[1, 1] + R[2, 2]) - 1.0), -1.0, 1.0)
    w = 0.5 * jnp.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin θ · axis
    s = jnp.sqrt(fold(jnp.add, w**2) + 1e-30)
    theta = jnp.arctan2(s, c)
    # θ / sin θ, with its Taylor series near 0 so the gradient stays finite at R = I
    safe_s = jnp.where(s < 1e-4, 1.0, s)
    scale = jnp.where(s < 1e-4, 1.0 + theta**2 / 6.0, theta / safe_s)
    return scale * w
