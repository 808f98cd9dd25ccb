"""The probe–neck contact: the neck's soft tissue as the contact itself.

The probe's tip and the neck are capsules.  Where they overlap by δ [m] (the tissue's indentation, along the
contact's normal n, from the probe into the neck), the tissue pushes back with a Kelvin–Voigt spring-damper
along n and the ultrasound gel's regularized Coulomb friction across it:

    f_n = max(k δ + c δ̇, 0)                                   [N]  (0 where the capsules do not overlap)
    f_t = μ f_n v_t / √(‖v_t‖² + v_s²)                          [N]  (v_t: the probe's sliding velocity on the neck)
    f   = f_n n + f_t                                               the probe's force on the neck (its reaction on the probe)

k = NECK_K scaled by the rollout's neck stiffness, c = scenario.neck_damping (10 N s/m) scaled by its square root
(so the tissue's damping ratio stays the nominal one's), μ = NECK_MU, v_s = SLIP_V.  The force is a function of the state alone
(the arm's pose and velocity, the neck's pose and velocity), so it has no solver, no iterations and no
one-cycle drop-outs: a contact of 10 N is 10 mm of indentation, which no 1 ms step undoes.  Until 2026-12-25 the
tissue was a 0.05 kg mass on slide-joint springs behind MuJoCo's stiff contact (0.18 mm at 10 N), which parted
for single cycles as the neck moved under the pressed probe (docs/design.md §7).

Explicit in time: the force of the state at a step's start acts through the step (``physics.advance``).  Stable at
1 ms while √(k/m) dt and c dt/m stay well below 2 for the probe's apparent mass m along n, and μ f_n dt/(v_s m)
across it: 8,400 N/m, the stiffest fibrotic neck, on ≈ 1 kg gives 0.09; the friction's 0.2 × 40 N / 0.01 m/s
at 1 ms on 1 kg, 0.8 (tests/test_scene.py presses and slides the probe on the stiffest neck).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core import linalg

NECK_K = 1000.0  # [N/m] the nominal tissue's stiffness along the contact's normal: 10 N indents it 10 mm
NECK_MU = 0.2  # the gel's friction coefficient (slippery)
SLIP_V = 0.01  # [m/s] the friction's regularization: full Coulomb friction above ≈ 2 SLIP_V of sliding, viscous below


class Tissue(NamedTuple):
    """One rollout's neck tissue: k () [N/m], c () [N s/m] (``tissue``)."""

    k: jax.Array
    c: jax.Array


def tissue(neck_stiffness: jax.Array, neck_damping: jax.Array) -> Tissue:
    """The tissue of a neck ``neck_stiffness`` () × the nominal one (k = NECK_K × it) with the damping
    ``neck_damping`` () [N s/m] (the rollout's: scenario.neck_damping × √neck_stiffness, ``scenario.randomize``)."""
    return Tissue(k=NECK_K * neck_stiffness, c=jnp.asarray(neck_damping, float))


class Contact(NamedTuple):
    """The two capsules' closest approach: depth () [m] their overlap (< 0: the gap between them), normal (3,) unit
    from the probe's axis toward the neck's, point (3,) halfway through the overlap, on the line between the axes."""

    depth: jax.Array
    normal: jax.Array
    point: jax.Array


def segment_closest(p0: jax.Array, p1: jax.Array, q0: jax.Array, q1: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The closest points (3,), (3,) of the segments p0–p1 and q0–q1 (neither of zero length): minimize
    ‖p0 + s (p1 − p0) − q0 − t (q1 − q0)‖ over s, t in [0, 1], the line–line solution clamped to the first
    segment, the second's parameter from it, and the first's again where that one was clamped."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, b = linalg.mm(d1, d1), linalg.mm(d2, d2), linalg.mm(d1, d2)
    c, f = linalg.mm(d1, r), linalg.mm(d2, r)
    denom = a * e - b * b  # ≥ 0, 0 for parallel segments
    parallel = denom <= 1e-9 * a * e
    s = jnp.where(parallel, 0.0, jnp.clip((b * f - c * e) / jnp.where(parallel, 1.0, denom), 0.0, 1.0))
    t_free = (b * s + f) / e
    t = jnp.clip(t_free, 0.0, 1.0)
    s = jnp.where(t_free < 0.0, jnp.clip(-c / a, 0.0, 1.0), jnp.where(t_free > 1.0, jnp.clip((b - c) / a, 0.0, 1.0), s))
    return p0 + s * d1, q0 + t * d2


def capsules(probe: tuple[jax.Array, jax.Array], r_probe: float, neck: tuple[jax.Array, jax.Array], r_neck: float
             ) -> Contact:
    """The contact of the probe's capsule (axis end points (3,), (3,), radius [m]) with the neck's."""
    p, q = segment_closest(*probe, *neck)
    dist = linalg.safe_norm(q - p)
    n = (q - p) / jnp.maximum(dist, 1e-9)
    depth = r_probe + r_neck - dist
    return Contact(depth=depth, normal=n, point=p + (r_probe - 0.5 * depth) * n)


def force(ct: Contact, v_rel: jax.Array, ts: Tissue) -> jax.Array:
    """(3,) [N] the probe's force on the neck, world frame, at the contact ``ct`` with the probe's velocity
    relative to the neck's surface v_rel (3,) [m/s] at its point: normal spring-damper and sliding friction
    (module docstring); 0 where the capsules do not touch."""
    rate = linalg.mm(v_rel, ct.normal)  # δ̇ [m/s]
    f_n = jnp.where(ct.depth > 0.0, jnp.maximum(ts.k * ct.depth + ts.c * rate, 0.0), 0.0)
    v_t = v_rel - rate * ct.normal
    return f_n * ct.normal + NECK_MU * f_n * v_t / jnp.sqrt(linalg.mm(v_t, v_t) + SLIP_V ** 2)
