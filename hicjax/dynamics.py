"""Arm dynamics and the dynamically decoupled task quantities of Ott's hierarchical compliance control.

Paper §III.  Main task x1 = 6-D TCP pose (J1 = 6×7 geometric Jacobian, world frame, linear over angular),
secondary task x2 = q1 (J2 = e1ᵀ).  Everything is a pure function of (scene, q[, q̇]) built on MJX's own
kinematics, so the model used by the controller is exactly the simulated one; the neck's slide joint is a
separate kinematic tree and is left out (all matrices here are the arm's 7×7 / 6×7 blocks).

C is the Christoffel Coriolis matrix, C_ij = ½ Σ_k (∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k, so that Ṁ − 2C is
skew-symmetric; it comes from ∂M/∂q, which a forward-mode Jacobian of MJX's composite-rigid-body M(q) gives
together with ∂J1/∂q in one pass (7 tangents).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax import so3
from hicjax.scene import Scene


class Kinematics(NamedTuple):
    """Position-level quantities of one state q.

    Attributes:
      M: (7, 7) joint-space inertia, armature included [kg m²].
      J1: (6, 7) TCP Jacobian, rows (v_x, v_y, v_z, ω_x, ω_y, ω_z), world frame.
      g: (7,) gravity torque: M q̈ + C q̇ + g = τ + τ_e [N m].
      p: (3,) TCP position, world [m].
      R: (3, 3) TCP orientation, columns = TCP axes in world.
      B: (7,) viscous joint damping of the model [N m s/rad] (passive torque −B q̇).
      frames_p: (8, 3), frames_R: (8, 3, 3) world frames of link1..link7 and the probe.
    """

    M: jax.Array
    J1: jax.Array
    g: jax.Array
    p: jax.Array
    R: jax.Array
    B: jax.Array
    frames_p: jax.Array
    frames_R: jax.Array


def quat_to_mat(quat: jax.Array) -> jax.Array:
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat
    return jnp.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def kinematics(scene: Scene, q: jax.Array) -> Kinematics:
    """Kinematics, composite inertia and gravity of the arm at joint angles q (7,).

    A serial-chain recursion over link1..link7 and the probe that reads every parameter (body poses,
    joint axes, masses, inertias, armature, gravity) from the ``mjx.Model``, so it is the simulated model
    (randomized models included).  Computed directly rather than through ``mjx.kinematics``: on the CPU
    the latter costs ~10 ms per call outside ``mjx.step`` (measured, hicjax/bench.py notes), this ~50 µs.
    Tests compare every output with native MuJoCo.
    """
    mx, ids = scene.mx, scene.ids
    chain = ids.link_bodies + (ids.probe_body,)
    joints = [int(scene.mj.dof_jntid[i]) for i in ids.arm_dof]
    R, p = jnp.eye(3, dtype=q.dtype), jnp.zeros(3, dtype=q.dtype)
    axes, anchors, coms, inertias, masses, frames = [], [], [], [], [], []
    for k, b in enumerate(chain):
        p = p + R @ mx.body_pos[b]
        R = R @ quat_to_mat(mx.body_quat[b])
        if k < len(joints):
            j = joints[k]
            a_local = mx.jnt_axis[j]
            axes.append(R @ a_local)
            anchors.append(p + R @ mx.jnt_pos[j])
            Rj = so3.exp(a_local * (q[k] - mx.qpos0[ids.arm_qpos[k]]))
            p = p + R @ (mx.jnt_pos[j] - Rj @ mx.jnt_pos[j])  # rotation about the anchor
            R = R @ Rj
        Ri = R @ quat_to_mat(mx.body_iquat[b])
        coms.append(p + R @ mx.body_ipos[b])
        inertias.append(Ri @ jnp.diag(mx.body_inertia[b]) @ Ri.T)
        masses.append(mx.body_mass[b])
        frames.append((p, R))
    axes, anchors = jnp.stack(axes), jnp.stack(anchors)  # (7, 3)
    n = len(joints)

    def point_jacobian(x, k):
        """(3, 7) linear and (3, 7) angular Jacobian of a point x fixed to chain body k."""
        mask = (np.arange(n) <= k).astype(np.float32)
        Jv = jnp.cross(axes, x[None, :] - anchors).T * mask
        Jw = axes.T * mask
        return Jv, Jw

    M = jnp.diag(mx.dof_armature[np.array(ids.arm_dof)])
    g = jnp.zeros(n, dtype=q.dtype)
    for k in range(len(chain)):
        Jv, Jw = point_jacobian(coms[k], min(k, n - 1))
        M = M + masses[k] * Jv.T @ Jv + Jw.T @ inertias[k] @ Jw
        g = g - masses[k] * Jv.T @ mx.opt.gravity
    p_tcp, R_tcp = frames[-1]
    x_tcp = p_tcp + R_tcp @ mx.site_pos[ids.tcp_site]
    R_tcp = R_tcp @ quat_to_mat(mx.site_quat[ids.tcp_site])
    Jv, Jw = point_jacobian(x_tcp, n - 1)
    B = mx.dof_damping[np.array(ids.arm_dof)]
    return Kinematics(M=M, J1=jnp.concatenate([Jv, Jw], axis=0), g=g, p=x_tcp, R=R_tcp, B=B,
                      frames_p=jnp.stack([f[0] for f in frames]), frames_R=jnp.stack([f[1] for f in frames]))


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


def kinematics_and_derivatives(scene: Scene, q: jax.Array) -> tuple[Kinematics, jax.Array, jax.Array]:
    """Kinematics at q with ∂M/∂q and ∂J1/∂q from one forward-mode pass.

    Returns:
      (kin, dM, dJ1) with dM[i, j, k] = ∂M_ij/∂q_k (7, 7, 7) and dJ1[i, j, k] = ∂J1_ij/∂q_k (6, 7, 7).
    """
    eye = jnp.eye(q.shape[0], dtype=q.dtype)
    jvp = lambda t: jax.jvp(lambda q_: kinematics(scene, q_), (q,), (t,))
    kin, tangents = jax.vmap(jvp, out_axes=(None, -1))(eye)  # tangent k along axis -1
    return kin, tangents.M, tangents.J1


def christoffel(dM: jax.Array, qd: jax.Array) -> jax.Array:
    """Christoffel Coriolis matrix C(q, q̇) (7, 7) from dM[i, j, k] = ∂M_ij/∂q_k."""
    Mdot = dM @ qd  # Ṁ_ij = Σ_k ∂_k M_ij q̇_k
    P = jnp.einsum("ijk,j->ik", dM, qd)  # P_ik = ∂_k (M q̇)_i
    return 0.5 * (Mdot + P - P.T)


def coriolis_matrix(scene: Scene, q: jax.Array, qd: jax.Array) -> jax.Array:
    """C(q, q̇): (7, 7), Christoffel form (Ṁ − 2C skew), C q̇ = qfrc_bias − g."""
    _, dM, _ = kinematics_and_derivatives(scene, q)
    return christoffel(dM, qd)


def null_space_basis(J1: jax.Array) -> jax.Array:
    """Z2: (1, 7) unit row spanning null(J1) for a full-rank (6, 7) J1.

    The generalized cross product of J1's rows: z_i = (−1)^i det(J1 without column i).  Unlike the SVD's
    last right-singular vector it is a polynomial in J1, hence smooth, sign-continuous along any path on
    which J1 keeps full rank, and differentiable in forward and reverse mode.
    """
    n = J1.shape[1]
    cols = np.array([[j for j in range(n) if j != i] for i in range(n)])  # (7, 6)
    minors = jax.vmap(lambda c: jnp.linalg.det(J1[:, c]))(cols)
    z = minors * (-1.0) ** np.arange(n)
    return (z / jnp.linalg.norm(z))[None, :]


class Decoupled(NamedTuple):
    """Decoupled task quantities of one state (Ott 2015; paper §III-B).

    Attributes:
      kin: the Kinematics at q.
      Z2: (1, 7) null-space base of J1.
      Z1: (6, 7) = (J1 M⁻¹ J1ᵀ)⁻¹ J1 M⁻¹.
      Jbar2: (1, 7) = (Z2 M Z2ᵀ)⁻¹ Z2 M.
      Jbar: (7, 7) = [J1; J̄2].  Jbar_inv: (7, 7) = [Z1ᵀ Z2ᵀ].
      Jbar_dot: (7, 7) time derivative of J̄ along q̇.
      Lam: (7, 7) = J̄⁻ᵀ M J̄⁻¹ = diag(Λ1, Λ2).
      mu: (7, 7) = (J̄⁻ᵀ C − Λ J̄̇) J̄⁻¹.
      C: (7, 7) Christoffel Coriolis matrix.
      v: (7,) = J̄ q̇ = [v1 (6); v2 (1)].
    """

    kin: Kinematics
    Z2: jax.Array
    Z1: jax.Array
    Jbar2: jax.Array
    Jbar: jax.Array
    Jbar_inv: jax.Array
    Jbar_dot: jax.Array
    Lam: jax.Array
    mu: jax.Array
    C: jax.Array
    v: jax.Array


def _decoupled_jacobian(M: jax.Array, J1: jax.Array):
    """(Z2, Z1, J̄2) from M and J1."""
    Z2 = null_space_basis(J1)
    MinvJ1T = jnp.linalg.solve(M, J1.T)  # M⁻¹ J1ᵀ (7, 6)
    Z1 = jnp.linalg.solve(J1 @ MinvJ1T, MinvJ1T.T)  # Λ1 J1 M⁻¹ (M symmetric)
    Z2M = Z2 @ M
    Jbar2 = Z2M / (Z2M @ Z2.T)
    return Z2, Z1, Jbar2


def decouple(scene: Scene, q: jax.Array, qd: jax.Array) -> Decoupled:
    """All decoupled quantities at (q (7,), q̇ (7,)), each computed once."""
    kin, dM, dJ1 = kinematics_and_derivatives(scene, q)
    C = christoffel(dM, qd)
    Mdot, J1dot = dM @ qd, dJ1 @ qd
    (Z2, Z1, Jbar2), (_, _, Jbar2dot) = jax.jvp(_decoupled_jacobian, (kin.M, kin.J1), (Mdot, J1dot))
    Jbar = jnp.concatenate([kin.J1, Jbar2], axis=0)
    Jbar_inv = jnp.concatenate([Z1.T, Z2.T], axis=1)
    Jbar_dot = jnp.concatenate([J1dot, Jbar2dot], axis=0)
    Lam = Jbar_inv.T @ kin.M @ Jbar_inv
    mu = (Jbar_inv.T @ C - Lam @ Jbar_dot) @ Jbar_inv
    return Decoupled(kin=kin, Z2=Z2, Z1=Z1, Jbar2=Jbar2, Jbar=Jbar, Jbar_inv=Jbar_inv, Jbar_dot=Jbar_dot,
                     Lam=Lam, mu=mu, C=C, v=Jbar @ qd)
