"""Arm dynamics and the dynamically decoupled task quantities of Ott's hierarchical compliance control.

Paper §III.  Main task x1 = 6-D TCP pose (J1 = 6×7 geometric Jacobian, world frame, linear over angular),
secondary task x2 = q1 (J2 = e1ᵀ).  Everything is a pure function of (scene, q[, q̇]) built on MJX's own
kinematics, so the model used by the controller is exactly the simulated one (all matrices here are the arm's
7×7 / 6×7 blocks; the scene's other bodies are mocap bodies without joints).

C is the Christoffel Coriolis matrix, C_ij = ½ Σ_k (∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k, so that Ṁ − 2C is
skew-symmetric; it and J̇1 come in closed form from the rates of the bodies' Jacobians along q̇ (the (7, 7, 7)
tensor ∂M/∂q is never formed); J̄̇2 follows from Ṁ = C + Cᵀ and Ż2, the normalized rate of J1's cofactors.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core import linalg, so3
from hicjax.core.signals import Decoupled, Kinematics
from hicjax.core.world import Scene


def quat_to_mat(quat: jax.Array) -> jax.Array:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return jnp.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class _Chain(NamedTuple):
    """World-frame geometry of the serial chain link1..link7, probe at q (internal to this module).

    axes, anchors: (7, 3) joint axes a_j and anchors o_j.  coms: (8, 3) body centres of mass c_b.
    inertias: (8, 3, 3) world inertias I_b about c_b.  masses: (8,).  frames_p (8, 3), frames_R (8, 3, 3).
    x_tcp (3,), R_tcp (3, 3): the TCP site.
    """

    axes: jax.Array
    anchors: jax.Array
    coms: jax.Array
    inertias: jax.Array
    masses: jax.Array
    frames_p: jax.Array
    frames_R: jax.Array
    x_tcp: jax.Array
    R_tcp: jax.Array


def _chain(scene: Scene, q: jax.Array) -> _Chain:
    mx, ids = scene.mx, scene.ids
    chain = ids.link_bodies + (ids.probe_body,)
    joints = [int(scene.mj.dof_jntid[i]) for i in ids.arm_dof]
    mm = linalg.mm
    R, p = jnp.eye(3, dtype=q.dtype), jnp.zeros(3, dtype=q.dtype)
    axes, anchors, coms, inertias, masses, frames = [], [], [], [], [], []
    for k, b in enumerate(chain):
        p = p + mm(R, mx.body_pos[b])
        R = mm(R, quat_to_mat(mx.body_quat[b]))
        if k < len(joints):
            j = joints[k]
            a_local = mx.jnt_axis[j]
            axes.append(mm(R, a_local))
            anchors.append(p + mm(R, mx.jnt_pos[j]))
            Rj = _hinge(a_local, q[k] - mx.qpos0[ids.arm_qpos[k]])
            p = p + mm(R, mx.jnt_pos[j] - mm(Rj, mx.jnt_pos[j]))  # rotation about the anchor
            R = mm(R, Rj)
        Ri = mm(R, quat_to_mat(mx.body_iquat[b]))
        coms.append(p + mm(R, mx.body_ipos[b]))
        inertias.append(mm(Ri * mx.body_inertia[b], Ri.T))
        masses.append(mx.body_mass[b])
        frames.append((p, R))
    p_tcp, R_tcp = frames[-1]
    return _Chain(axes=jnp.stack(axes), anchors=jnp.stack(anchors), coms=jnp.stack(coms),
                  inertias=jnp.stack(inertias), masses=jnp.stack(masses),
                  frames_p=jnp.stack([f[0] for f in frames]), frames_R=jnp.stack([f[1] for f in frames]),
                  x_tcp=p_tcp + mm(R_tcp, mx.site_pos[ids.tcp_site]),
                  R_tcp=mm(R_tcp, quat_to_mat(mx.site_quat[ids.tcp_site])))


def _hinge(a: jax.Array, theta: jax.Array) -> jax.Array:
    """Rotation (3, 3) by theta [rad] about the unit axis a (3,): I + sin θ [a]× + (1 − cos θ) [a]×²."""
    K = so3.hat(a)
    return jnp.eye(3, dtype=theta.dtype) + jnp.sin(theta) * K + (1.0 - jnp.cos(theta)) * linalg.mm(K, K)


def _moved_by(n_bodies: int, n: int) -> np.ndarray:
    """(n_bodies, n) mask: joint j moves chain body b (the probe, last, hangs on joint n − 1)."""
    return (np.arange(n)[None, :] <= np.minimum(np.arange(n_bodies), n - 1)[:, None]).astype(np.float32)


def _jacobians(ch: _Chain, x: jax.Array, mask: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Linear (..., 3, 7) and angular (..., 3, 7) Jacobians of points x (..., 3) with joint masks (..., 7)."""
    r = x[..., None, :] - ch.anchors  # (..., 7, 3) r_j = x − o_j
    Jv = jnp.swapaxes(jnp.cross(ch.axes, r), -1, -2) * mask[..., None, :]
    Jw = jnp.swapaxes(jnp.broadcast_to(ch.axes, r.shape), -1, -2) * mask[..., None, :]
    return Jv, Jw


def kinematics(scene: Scene, q: jax.Array) -> Kinematics:
    """Kinematics, composite inertia and gravity of the arm at joint angles q (7,).

    A serial-chain recursion over link1..link7 and the probe that reads every parameter (body poses,
    joint axes, masses, inertias, armature, gravity) from the ``mjx.Model``, so it is the simulated model
    (randomized models included).  Computed directly rather than through ``mjx.kinematics``: on the CPU
    the latter costs ~10 ms per call outside ``mjx.step`` (measured, hicjax/bench.py notes), this ~30 µs.
    Tests compare every output with native MuJoCo.
    """
    return _kinematics(scene, _chain(scene, q))[0]


def _kinematics(scene: Scene, ch: _Chain):
    """(Kinematics, Jv (8, 3, 7), Jw (8, 3, 7), body masks (8, 7)) from the chain geometry."""
    mx, ids = scene.mx, scene.ids
    n = ch.axes.shape[0]
    mask = _moved_by(ch.coms.shape[0], n)
    Jv, Jw = _jacobians(ch, ch.coms, mask)  # of the bodies' centres of mass
    mJv, IJw = ch.masses[:, None, None] * Jv, linalg.einsum("bxy,byj->bxj", ch.inertias, Jw)
    M = (jnp.diag(mx.dof_armature[np.array(ids.arm_dof)])
         + linalg.einsum("bxi,bxj->ij", mJv, Jv) + linalg.einsum("bxi,bxj->ij", Jw, IJw))
    g = -linalg.einsum("bxi,x->i", mJv, mx.opt.gravity)
    Jv_t, Jw_t = _jacobians(ch, ch.x_tcp, jnp.ones(n, dtype=ch.x_tcp.dtype))
    kin = Kinematics(M=M, J1=jnp.concatenate([Jv_t, Jw_t], axis=0), g=g, p=ch.x_tcp, R=ch.R_tcp,
                     B=mx.dof_damping[np.array(ids.arm_dof)], frames_p=ch.frames_p, frames_R=ch.frames_R)
    return kin, Jv, Jw, mask


def probe_point(kin: Kinematics, x) -> jax.Array:
    """(3,) world position of a point x (3,) given in the probe's body frame (its centre of mass, its tip's ends)."""
    return kin.frames_p[-1] + linalg.mm(kin.frames_R[-1], jnp.asarray(x, kin.frames_p.dtype))


def point_jacobian(kin: Kinematics, x: jax.Array, k) -> jax.Array:
    """(3, 7) linear Jacobian of a world point x (3,) moving with chain body k (0 = link1, ..., 7 = probe;
    may be traced)."""
    n = kin.M.shape[0]
    axes = kin.frames_R[:n, :, 2]  # every hinge of the Panda turns about its body's z axis (MJCF)
    anchors = kin.frames_p[:n]
    mask = (jnp.arange(n) <= k).astype(x.dtype)
    return jnp.cross(axes, x[None, :] - anchors).T * mask


def mass_matrix(scene: Scene, q: jax.Array) -> jax.Array:
    """M(q): (7, 7) [kg m²]."""
    return kinematics(scene, q).M


def task_jacobian(scene: Scene, q: jax.Array) -> jax.Array:
    """J1(q): (6, 7), TCP, world frame, linear over angular."""
    return kinematics(scene, q).J1


def gravity(scene: Scene, q: jax.Array) -> jax.Array:
    """g(q): (7,) [N m]."""
    return kinematics(scene, q).g


def _jacobian_rates(ch: _Chain, x: jax.Array, mask: jax.Array, qd: jax.Array) -> tuple[jax.Array, jax.Array]:
    """J̇v (..., 3, 7) and J̇w (3, 7) along q̇ (7,) of points x (..., 3) with joint masks (..., 7).

    Column j of Jv is a_j × (x − o_j) and of Jw is a_j: the axis turns with its body, ȧ_j = ω_j × a_j with
    ω_j = Σ_{k ≤ j} a_k q̇_k, the anchor moves with ȯ_j = Σ_{k < j} q̇_k a_k × (o_j − o_k), the point with
    ẋ = Jv q̇; so d/dt (a_j × (x − o_j)) = ȧ_j × (x − o_j) + a_j × (ẋ − ȯ_j).
    """
    a, o = ch.axes, ch.anchors
    aq = a * qd[:, None]
    w = jnp.cumsum(aq, axis=0)  # ω_j = Σ_{k ≤ j} a_k q̇_k (7, 3)
    a_dot = jnp.cross(w, a)
    aqxo = jnp.cross(aq, o)
    o_dot = jnp.cross(w - aq, o) - (jnp.cumsum(aqxo, axis=0) - aqxo)  # sums over k < j
    r = x[..., None, :] - o  # (..., 7, 3)
    x_dot = sum(jnp.cross(aq[j], r[..., j, :]) * mask[..., j, None] for j in range(a.shape[0]))  # (..., 3) = Jv q̇
    Jv_dot = jnp.cross(a_dot, r) + jnp.cross(a, x_dot[..., None, :] - o_dot)  # (..., 7, 3)
    return jnp.swapaxes(Jv_dot * mask[..., :, None], -1, -2), a_dot.T


def kinematics_and_rates(scene: Scene, q: jax.Array, qd: jax.Array) -> tuple[Kinematics, jax.Array, jax.Array]:
    """Kinematics at q with the Christoffel C(q, q̇) and J̇1 along q̇ in closed form, without ∂M/∂q.

    M = Σ_b m_b Jv_bᵀ Jv_b + Jw_bᵀ I_b Jw_b (+ armature).  The linear part's Christoffel matrix is
    Σ_b m_b Jv_bᵀ J̇v_b, because the columns of a point's Jacobian are partial derivatives of one map
    (∂_k Jv_j = ∂_j Jv_k).  The angular part's ∂_k M = T + Tᵀ (transposed in i, j) with
      T_ijk = [k > i] (a_i × a_k) · (Σ_{b ≥ max(j, k)} I_b) a_j
    (∂_k Jw_b,i = a_k × a_i for k < i, and ∂_k I_b = [a_k]× I_b − I_b [a_k]× cancel except for k > i; the bodies
    moved by joints i, j, k are those from max(i, j, k) on), whose contractions with q̇ give
    C = ½ (Ṁ + P − Pᵀ), Ṁ_ij = Σ_k ∂_k M_ij q̇_k, P_ik = Σ_j ∂_k M_ij q̇_j, with (7, 7, 3) intermediates only.
    Exact; tests check C, Ṁ − 2C skew and J̇1 against finite differences of native MuJoCo.

    Returns:
      (kin, C (7, 7), J1dot (6, 7)).  Ṁ = C + Cᵀ.
    """
    ch = _chain(scene, q)
    kin, Jv, Jw, mask = _kinematics(scene, ch)
    n = q.shape[0]
    Jv_dot, _ = _jacobian_rates(ch, ch.coms, mask, qd)  # (8, 3, 7)
    C = linalg.einsum("bxi,bxj->ij", ch.masses[:, None, None] * Jv, Jv_dot)
    a = ch.axes
    I_from = jnp.cumsum(ch.inertias[::-1], axis=0)[::-1][:n]  # (7, 3, 3): Σ_{b ≥ m} I_b
    Ia = linalg.einsum("mxy,jy->mjx", I_from, a)[np.maximum.outer(np.arange(n), np.arange(n)), np.arange(n)[:, None]]
    axa = jnp.cross(a[:, None, :], a[None, :, :]) * (np.arange(n)[None, :] > np.arange(n)[:, None])[..., None]
    A = linalg.einsum("ikx,jkx->ij", axa * qd[None, :, None], Ia)  # Σ_k T_ijk q̇_k
    P = (linalg.einsum("ikx,kx->ik", axa, linalg.einsum("j,jkx->kx", qd, Ia))
         + linalg.einsum("kx,ikx->ik", linalg.einsum("j,jkx->kx", qd, axa), Ia))  # Σ_j (T_ijk + T_jik) q̇_j
    C = C + 0.5 * (A + A.T + P - P.T)
    Jv_t_dot, Jw_t_dot = _jacobian_rates(ch, ch.x_tcp, jnp.ones(n, dtype=q.dtype), qd)
    return kin, C, jnp.concatenate([Jv_t_dot, Jw_t_dot], axis=0)


def coriolis_matrix(scene: Scene, q: jax.Array, qd: jax.Array) -> jax.Array:
    """C(q, q̇): (7, 7), Christoffel form (Ṁ − 2C skew), C q̇ = qfrc_bias − g."""
    return kinematics_and_rates(scene, q, qd)[1]


def null_space_basis(J1: jax.Array) -> jax.Array:
    """Z2: (1, 7) unit row spanning null(J1) for a full-rank (6, 7) J1 (damped at singularities: ``_unit``).

    The generalized cross product of J1's rows: z_i = (−1)^i det(J1 without column i)
    (``linalg.cofactors``).  Unlike the SVD's last right-singular vector it is a polynomial in J1, hence
    smooth, sign-continuous along any path on which J1 keeps full rank, and differentiable in forward and
    reverse mode.
    """
    return _unit(linalg.cofactors(J1))[0][None, :]


SINGULAR_W = 5e-3  # ‖z‖ = Π σ_i(J1) below which the decoupling is damped (sampled states: ≥ 0.026, home 0.074)
SINGULAR_DAMPING = 1e-2  # λ² added to J1 M⁻¹ J1ᵀ at a singularity (its eigenvalues are ~0.1–100 elsewhere)


def singularity_gate(w: jax.Array) -> jax.Array:
    """(1 − w/w0)² for w = ‖z‖ < w0 = SINGULAR_W, else 0: zero (exactly) away from singularities, C¹ at w0."""
    return jnp.where(w < SINGULAR_W, (1.0 - w / SINGULAR_W) ** 2, 0.0)


def _unit(z: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(Z2 = z / √(z·z + (g w0)²), that norm, the gate g = singularity_gate(‖z‖)) for the cofactors z (7,) of J1:
    z/‖z‖ away from singularities, bounded where ‖z‖ → 0."""
    zz = linalg.mm(z, z)
    gate = jax.lax.stop_gradient(singularity_gate(jnp.sqrt(zz)))  # no gradient: √ at z = 0 has none
    z_norm = jnp.sqrt(zz + (gate * SINGULAR_W) ** 2)
    return z / z_norm, z_norm, gate


def decouple(scene: Scene, q: jax.Array, qd: jax.Array) -> Decoupled:
    """All decoupled quantities at (q (7,), q̇ (7,)), each computed once.

    Time derivatives along q̇: Z2 = z/|z| with z the cofactors of J1 gives Ż2 = (ż − Z2 (Z2·ż))/|z|, ż the
    (polynomial) derivative of the cofactors along J̇1 — equal to −J1⁺ J̇1 Z2ᵀ, as J1 Z2ᵀ = 0 and |Z2| = 1 —
    and J̄2 = Z2 M / s with s = Z2 M Z2ᵀ gives J̄̇2 = (Ż2 M + Z2 Ṁ − J̄2 ṡ)/s, ṡ = 2 Ż2 M Z2ᵀ + Z2 Ṁ Z2ᵀ.
    The solves with M and Λ1⁻¹ = J1 M⁻¹ J1ᵀ (both positive definite) go through ``linalg.cholesky``.

    Singularity robustness: ‖z‖ = Π σ_i(J1) → 0 where J1 loses rank, and Ott's decoupling is undefined there
    (Λ1 and Ż2 blow up; in float32 the Cholesky of J1 M⁻¹ J1ᵀ fails).  Below ‖z‖ = SINGULAR_W a smooth gate
    g (``singularity_gate``) adds g·SINGULAR_DAMPING to J1 M⁻¹ J1ᵀ (a damped inverse) and normalizes Z2 by
    √(‖z‖² + (g·SINGULAR_W)²), so that Z2 and its rate stay bounded (the null-space terms fade there).  At
    ‖z‖ ≥ SINGULAR_W, g = 0 and every quantity is exactly the undamped one (tests/test_dynamics.py).
    """
    mm = linalg.mm
    kin, C, J1dot = kinematics_and_rates(scene, q, qd)
    M, J1 = kin.M, kin.J1
    Mdot = C + C.T
    z, zdot = jax.jvp(linalg.cofactors, (J1,), (J1dot,))  # z ∝ Z2, and its rate along q̇
    Z2, z_norm, gate = _unit(z)  # (7,) = null_space_basis(J1)
    Z2dot = (zdot - Z2 * mm(Z2, zdot)) / z_norm  # d/dt z/√(z·z + ε²) for a constant ε
    M_chol = linalg.cholesky(M)
    MinvJ1T = linalg.cho_solve(M_chol, J1.T)  # M⁻¹ J1ᵀ (7, 6)
    A = mm(J1, MinvJ1T) + gate * SINGULAR_DAMPING * jnp.eye(6, dtype=M.dtype)  # Λ1⁻¹, damped near singularities
    Z1 = linalg.cho_solve(linalg.cholesky(A), MinvJ1T.T)  # Λ1 J1 M⁻¹ (M symmetric)
    MZ2, MdotZ2 = mm(M, Z2), mm(Mdot, Z2)  # (M, Ṁ symmetric: Z2 M = (M Z2)ᵀ)
    s = mm(Z2, MZ2)
    Jbar2 = MZ2 / s
    sdot = 2.0 * mm(Z2dot, MZ2) + mm(Z2, MdotZ2)
    Jbar2dot = (mm(M, Z2dot) + MdotZ2 - Jbar2 * sdot) / s
    Jbar = jnp.concatenate([kin.J1, Jbar2[None, :]], axis=0)
    Jbar_inv = jnp.concatenate([Z1.T, Z2[:, None]], axis=1)
    Jbar_dot = jnp.concatenate([J1dot, Jbar2dot[None, :]], axis=0)
    Lam = mm(mm(Jbar_inv.T, M), Jbar_inv)
    mu = mm(mm(Jbar_inv.T, C) - mm(Lam, Jbar_dot), Jbar_inv)
    return Decoupled(kin=kin, Z2=Z2[None, :], Z1=Z1, Jbar2=Jbar2[None, :], Jbar=Jbar, Jbar_inv=Jbar_inv,
                     Jbar_dot=Jbar_dot, Lam=Lam, mu=mu, C=C, v=mm(Jbar, qd), M_chol=M_chol)
