"""An independent reference of the hierarchical compliance law: float64 NumPy on native MuJoCo.

Written apart from hicjax.sim.dynamics / hicjax.control.controller (which build M, J1 and their derivatives from our own
serial-chain kinematics in JAX): here M comes from ``mujoco.mj_fullM``, J1 from ``mujoco.mj_jacSite`` at the
TCP site, g from ``qfrc_bias`` at q̇ = 0, and ∂M/∂q and J̇1 from central finite differences of those.  The
null-space base Z2 is the normalized generalized cross product of J1's rows (the same definition, so the
sign convention matches), computed by NumPy determinants.  Tests compare it with the JAX law on the same
states and in closed loop; ``hicjax bench`` times it as the CPU alternative to hicjax.
"""

from __future__ import annotations

import mujoco
import numpy as np

H_FD = 1e-6  # central-difference step for ∂M/∂q and J̇1


class Reference:
    """The law on a native model ``m`` (the scene's MjModel); an own MjData is used for the evaluations."""

    def __init__(self, m: mujoco.MjModel, tcp_site: int):
        self.m, self.site = m, tcp_site
        self.d = mujoco.MjData(m)
        self.n = 7
        self.B = m.dof_damping[:7].copy()
        self.tau_max = m.actuator_ctrlrange[:7, 1].copy()  # [N m], the motors' limits

    def _at(self, q, qd=None):
        """(M (7, 7), J1 (6, 7), p (3,), R (3, 3), bias (7,)) at (q, q̇)."""
        m, d = self.m, self.d
        d.qpos[:7], d.qvel[:] = q, 0.0
        if qd is not None:
            d.qvel[:7] = qd
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, self.site)
        return (M[:7, :7], np.vstack([jp, jr])[:, :7], d.site_xpos[self.site].copy(),
                d.site_xmat[self.site].reshape(3, 3).copy(), d.qfrc_bias[:7].copy())

    @staticmethod
    def z2(J1):
        """(7,) unit null-space base: z_i = (−1)^i det(J1 without column i), normalized."""
        z = np.array([(-1.0) ** i * np.linalg.det(np.delete(J1, i, axis=1)) for i in range(J1.shape[1])])
        return z / np.linalg.norm(z)

    def _decoupled(self, M, J1):
        Z2 = self.z2(J1)[None, :]
        MinvJ1T = np.linalg.solve(M, J1.T)
        Z1 = np.linalg.solve(J1 @ MinvJ1T, MinvJ1T.T)
        Jbar2 = (Z2 @ M) / (Z2 @ M @ Z2.T)[0, 0]
        return Z2, Z1, Jbar2

    def terms(self, q, qd):
        """Every quantity of the law at (q, q̇): a dict of NumPy arrays (see hicjax.core.signals.Decoupled)."""
        h = H_FD
        M, J1, p, R, g = self._at(q)
        dM = np.stack([(self._at(q + h * e)[0] - self._at(q - h * e)[0]) / (2 * h) for e in np.eye(7)], -1)
        # Christoffel symbols of the first kind: C_ij = Σ_k ½ (∂_k M_ij + ∂_j M_ik − ∂_i M_jk) q̇_k
        C = 0.5 * (np.einsum("ijk,k->ij", dM, qd) + np.einsum("ikj,k->ij", dM, qd) - np.einsum("jki,k->ij", dM, qd))
        J1_dot = (self._at(q + h * qd)[1] - self._at(q - h * qd)[1]) / (2 * h)
        M_dot = np.einsum("ijk,k->ij", dM, qd)
        Z2, Z1, Jbar2 = self._decoupled(M, J1)
        # J̄2̇ by a central difference of the decoupled Jacobian along (Ṁ, J̇1)
        Jbar2_dot = (self._decoupled(M + h * M_dot, J1 + h * J1_dot)[2]
                     - self._decoupled(M - h * M_dot, J1 - h * J1_dot)[2]) / (2 * h)
        Jbar = np.vstack([J1, Jbar2])
        Jbar_inv = np.hstack([Z1.T, Z2.T])
        Jbar_dot = np.vstack([J1_dot, Jbar2_dot])
        Lam = Jbar_inv.T @ M @ Jbar_inv
        mu = (Jbar_inv.T @ C - Lam @ Jbar_dot) @ Jbar_inv
        return {"M": M, "J1": J1, "p": p, "R": R, "g": g, "C": C, "Z2": Z2, "Z1": Z1, "Jbar2": Jbar2,
                "Jbar": Jbar, "Jbar_inv": Jbar_inv, "Lam": Lam, "mu": mu, "v": Jbar @ qd}

    def torque(self, q, qd, des_p, des_R, des_v, des_a, des_q1, K1, K2, *, zeta=1.0, lambda_damping=0.0,
               use_tau_d=1.0, friction_comp=1.0, kinematic_null=0.0):
        """(τ (7,) saturated, τ_cmd (7,), terms) of τ = g + B q̇ + τ_d + J1ᵀF1 + J̄2ᵀ(Z2 J2ᵀ)(−K2 x̃2 − D2 q̇1);
        ``kinematic_null`` = 1: (I − J1ᵀ J1ᵀ⁺) e1 (−K2 x̃2 − D2 q̇1) for the last term and C q̇ for τ_d."""
        t = self.terms(q, qd)
        J1, Lam, mu, v = t["J1"], t["Lam"], t["mu"], t["v"]
        sK1, sK2 = np.sqrt(K1), np.sqrt(K2)
        w, V = np.linalg.eigh(Lam[:6, :6])
        sL1 = (V * np.sqrt(np.maximum(w, 0.0))) @ V.T
        D1 = (1 - lambda_damping) * np.diag(2 * sK1) + lambda_damping * zeta * (sL1 * sK1[None, :] + sK1[:, None] * sL1)
        D2 = (1 - lambda_damping) * 2 * sK2 + lambda_damping * 2 * zeta * np.sqrt(Lam[6, 6]) * sK2
        dR = t["R"] @ des_R.T
        x1_err = np.r_[t["p"] - des_p, _so3_log(dR)]
        F1 = Lam[:6, :6] @ des_a + mu[:6, :6] @ des_v - K1 * x1_err - D1 @ (J1 @ qd - des_v)
        x2_err = q[0] - des_q1
        f2 = -K2 * x2_err - D2 * qd[0]
        if kinematic_null:
            P = np.eye(7) - J1.T @ np.linalg.pinv(J1.T)  # kinematic null-space projector
            tau2, tau_d = P[:, 0] * f2, t["C"] @ qd
        else:
            tau2 = t["Jbar2"][0] * t["Z2"][0, 0] * f2
            tau_d = use_tau_d * (J1.T @ (mu[:6, 6:] @ v[6:]) + t["Jbar2"].T @ (mu[6:, :6] @ v[:6]))
        tau_cmd = t["g"] + friction_comp * self.B * qd + tau_d + J1.T @ F1 + tau2
        return np.clip(tau_cmd, -self.tau_max, self.tau_max), tau_cmd, {**t, "x1_err": x1_err, "x2_err": x2_err}


def _so3_log(R):
    """Rotation vector of R (3,), by the axis–angle formula (θ < π)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return 0.5 * w if th < 1e-8 else th / (2.0 * np.sin(th)) * w


def regulate(m: mujoco.MjModel, tcp_site: int, q0, steps: int, K1, K2, *, q_target=None, **law):
    """Closed loop on native MuJoCo (mj_step, 1 kHz): the law regulates to the TCP pose and q1 of ``q_target``
    (default q0), starting at rest at q0.  Returns per-step (q (steps, 7), τ (steps, 7)) before each step."""
    ref = Reference(m, tcp_site)
    _, _, p_d, R_d, _ = ref._at(np.asarray(q_target if q_target is not None else q0, float))
    q1_d = float((q_target if q_target is not None else q0)[0])
    d = mujoco.MjData(m)
    d.qpos[:7] = q0
    mujoco.mj_forward(m, d)
    qs, taus = np.zeros((steps, 7)), np.zeros((steps, 7))
    zero6 = np.zeros(6)
    for k in range(steps):
        q, qd = d.qpos[:7].copy(), d.qvel[:7].copy()
        tau, _, _ = ref.torque(q, qd, p_d, R_d, zero6, zero6, q1_d, K1, K2, **law)
        qs[k], taus[k] = q, tau
        d.ctrl[:7] = tau
        mujoco.mj_step(m, d)
    return qs, taus


def _so3_exp(w):
    th = np.linalg.norm(w)
    if th < 1e-12:
        return np.eye(3)
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / th
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k


def wait_then_recover(m: mujoco.MjModel, tcp_site: int, d0: mujoco.MjData, steps: int, K1, K2, *, known_at: float,
                      T_rec: float, p_target, R_target, x2d_every: int = 100, **law):
    """The first seconds of a scan on native MuJoCo, written apart from hicjax.control.modes: waiting (hold the
    start pose and q1) until ``known_at`` [s], then recovery — a min-jerk from the pose at that instant to
    (p_target (3,), R_target (3, 3)) over T_rec [s], position p0 + (p1 − p0)s(τ), orientation R0 Exp(s Log(R0ᵀR1)),
    s = 10τ³ − 15τ⁴ + 6τ⁵, tracked with the tracking form (ẋ1d, ẍ1d), x2d ← q1 every ``x2d_every`` cycles.
    Full stiffness throughout (valid before the probe touches anything).  ``d0`` is copied.  Returns per
    cycle (q (steps, 7), τ (steps, 7)) before each step."""
    ref = Reference(m, tcp_site)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.mocap_pos[:], d.mocap_quat[:] = d0.qpos, d0.qvel, d0.mocap_pos, d0.mocap_quat
    mujoco.mj_forward(m, d)
    _, _, p_hold, R_hold, _ = ref._at(d.qpos[:7].copy())
    q1_hold = float(d.qpos[0])
    k_rec = int(round(known_at / m.opt.timestep))
    dt = m.opt.timestep
    qs, taus = np.zeros((steps, 7)), np.zeros((steps, 7))
    zero6 = np.zeros(6)
    for k in range(steps):
        q, qd = d.qpos[:7].copy(), d.qvel[:7].copy()
        if k < k_rec:
            des = (p_hold, R_hold, zero6, zero6, q1_hold)
        else:
            j = k - k_rec
            if j == 0:
                _, _, p0, R0, _ = ref._at(q)
                phi = _so3_log(R0.T @ R_target)
            if j % x2d_every == 0:
                x2d = float(q[0])
            tau_ = min(j * dt / T_rec, 1.0)
            s = tau_**3 * (10 - 15 * tau_ + 6 * tau_**2)
            sd = 30 * tau_**2 * (1 - tau_) ** 2 / T_rec
            sdd = 60 * tau_ * (1 - tau_) * (1 - 2 * tau_) / T_rec**2
            dp, w = p_target - p0, R0 @ phi
            des = (p0 + dp * s, R0 @ _so3_exp(s * phi), np.r_[dp, w] * sd, np.r_[dp, w] * sdd, x2d)
        tau, _, _ = ref.torque(q, qd, *des, K1, K2, **law)
        qs[k], taus[k] = q, tau
        d.ctrl[:7] = tau
        mujoco.mj_step(m, d)
    return qs, taus
