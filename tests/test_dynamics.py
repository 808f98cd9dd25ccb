"""Arm dynamics and decoupling in float64 against native MuJoCo and finite differences."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import hicjax
from hicjax.sim import dynamics
from tests.conftest import random_arm_states

pytestmark = pytest.mark.quick

TOL = 1e-9  # float64 against float64 native MuJoCo
TOL_FD = 1e-6  # against central finite differences with h = 1e-6


@pytest.fixture(scope="module")
def x64():
    with jax.enable_x64(True):
        scene = hicjax.load_scene()
        yield scene, jax.jit(lambda q, qd: dynamics.decouple(scene, q, qd))


def _native(scene, q, qd=None):
    m = scene.mj
    d = mujoco.MjData(m)
    d.qpos[:7] = q
    if qd is not None:
        d.qvel[:7] = qd
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, scene.ids.tcp_site)
    return d, M[:7, :7], np.r_[jp, jr][:, :7]


def test_against_native_mujoco(x64):
    scene, decouple = x64
    for q, qd in zip(*random_arm_states(scene, 6, seed=1)):
        dec = decouple(q, qd)
        d0, M, J1 = _native(scene, q)  # q̇ = 0: qfrc_bias = g
        dv, _, _ = _native(scene, q, qd)
        np.testing.assert_allclose(dec.kin.M, M, atol=TOL)
        np.testing.assert_allclose(dec.kin.J1, J1, atol=TOL)
        np.testing.assert_allclose(dec.kin.g, d0.qfrc_bias[:7], atol=TOL)
        np.testing.assert_allclose(dec.kin.p, d0.site_xpos[scene.ids.tcp_site], atol=TOL)
        np.testing.assert_allclose(dec.kin.R.ravel(), d0.site_xmat[scene.ids.tcp_site], atol=TOL)
        np.testing.assert_allclose(dec.C @ qd, dv.qfrc_bias[:7] - d0.qfrc_bias[:7], atol=TOL)


def test_public_functions_agree_with_native_mujoco(x64):
    """The library's single-quantity functions: mass_matrix, task_jacobian, gravity, coriolis_matrix."""
    scene, _ = x64
    for q, qd in zip(*random_arm_states(scene, 2, seed=4)):
        d0, M, J1 = _native(scene, q)
        dv, _, _ = _native(scene, q, qd)
        np.testing.assert_allclose(dynamics.mass_matrix(scene, jnp.asarray(q)), M, atol=TOL)
        np.testing.assert_allclose(dynamics.task_jacobian(scene, jnp.asarray(q)), J1, atol=TOL)
        np.testing.assert_allclose(dynamics.gravity(scene, jnp.asarray(q)), d0.qfrc_bias[:7], atol=TOL)
        C = dynamics.coriolis_matrix(scene, jnp.asarray(q), jnp.asarray(qd))
        np.testing.assert_allclose(C @ qd, dv.qfrc_bias[:7] - d0.qfrc_bias[:7], atol=TOL)


def test_coriolis_and_jdot_against_finite_differences(x64):
    scene, decouple = x64
    h = 1e-6
    for q, qd in zip(*random_arm_states(scene, 4, seed=2)):
        dec = decouple(q, qd)
        dM = np.stack([(_native(scene, q + h * e)[1] - _native(scene, q - h * e)[1]) / (2 * h) for e in np.eye(7)], -1)
        C_fd = 0.5 * (np.einsum("ijk,k->ij", dM, qd) + np.einsum("ikj,k->ij", dM, qd) - np.einsum("jki,k->ij", dM, qd))
        np.testing.assert_allclose(dec.C, C_fd, atol=TOL_FD)
        J_dot_fd = (_native(scene, q + h * qd)[2] - _native(scene, q - h * qd)[2]) / (2 * h)
        np.testing.assert_allclose(dec.Jbar_dot[:6], J_dot_fd, atol=TOL_FD)
        M_dot_fd = np.einsum("ijk,k->ij", dM, qd)
        S = M_dot_fd - 2 * dec.C
        np.testing.assert_allclose(S, -S.T, atol=TOL_FD)  # Ṁ − 2C skew


def test_decoupling_identities(x64):
    scene, decouple = x64
    for q, qd in zip(*random_arm_states(scene, 6, seed=4)):
        dec = decouple(q, qd)
        M, J1 = dec.kin.M, dec.kin.J1
        np.testing.assert_allclose(dec.Z1 @ M @ dec.Z2.T, 0.0, atol=1e-10)
        np.testing.assert_allclose(dec.Z1 @ J1.T, np.eye(6), atol=1e-10)
        np.testing.assert_allclose(dec.Z2 @ dec.Jbar2.T, [[1.0]], atol=1e-10)
        np.testing.assert_allclose(dec.Jbar @ dec.Jbar_inv, np.eye(7), atol=1e-10)
        np.testing.assert_allclose(dec.Lam[:6, 6:], 0.0, atol=1e-10)
        mu, v = dec.mu, dec.v
        tau_d = J1.T @ mu[:6, 6:] @ v[6:] + dec.Jbar2.T @ mu[6:, :6] @ v[:6]
        assert abs(float(tau_d @ qd)) < 1e-10 * max(1.0, float(jnp.abs(tau_d).max()))
        assert float(jnp.abs(tau_d).max()) > 1e-4, "τ_d should not vanish at a generic moving state"
        np.testing.assert_allclose(J1 @ dec.Z2.T, 0.0, atol=1e-10)
        np.testing.assert_allclose(jnp.linalg.norm(dec.Z2), 1.0, atol=1e-12)
        y_svd = np.linalg.svd(np.asarray(J1))[2][-1]
        assert abs(abs(float(y_svd @ dec.Z2[0])) - 1.0) < 1e-10, "Z2 equals the SVD's null vector up to sign"


def test_null_space_basis_is_sign_continuous(x64):
    """Along a 2 s random motion Z2 never flips (the SVD's null vector may, and is not used)."""
    scene, _ = x64
    z2 = jax.jit(lambda q: dynamics.null_space_basis(dynamics.task_jacobian(scene, q)))
    m = scene.mj
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d_static = mujoco.MjData(m)
    r = np.random.default_rng(5)
    amp, freq, phase = r.uniform(2, 6, 7) * np.r_[1, 1, 1, 1, 0.2, 0.2, 0.2], r.uniform(0.5, 2, 7), r.uniform(0, 6, 7)
    prev, dots, moved = None, [], []
    for k in range(2000):
        d_static.qpos[:] = d.qpos
        mujoco.mj_forward(m, d_static)
        d.ctrl[:] = d_static.qfrc_bias[:7] + amp * np.sin(2 * np.pi * freq * k * 1e-3 + phase)
        mujoco.mj_step(m, d)
        if k % 10 == 0:
            z = np.asarray(z2(d.qpos[:7]))[0]
            if prev is not None:
                dots.append(z @ prev)
            prev = z
            moved.append(d.qpos[:7].copy())
    assert np.ptp(np.array(moved), axis=0).max() > 0.3, "the random motion should move the arm"
    assert min(dots) > 0.9


def test_reference_law_matches_the_jax_law(x64):
    """hicjax.control.reference (NumPy, mj_fullM / mj_jacSite, finite-difference ∂M/∂q and J̇1) against
    dynamics.decouple + controller.torque in float64 on random states and desired values: Λ, μ to 1e-5
    relative to their scale, τ to 1e-5 N m (the FD steps' truncation error); both damping rules, and the
    kinematic null-space ablation on the last two states."""
    from hicjax.control import reference
    from hicjax.control import controller as ctl

    scene, decouple = x64
    ref = reference.Reference(scene.mj, scene.ids.tcp_site)
    from hicjax.core import config
    from hicjax.cycle import plan

    law = jax.jit(lambda dec, qd, q1, des, K1, K2, p: ctl.torque(dec, qd, q1, des, K1, K2, p))
    # the rollouts' form under controller.damping: paper (Λ1^½ not computed at all)
    law_paper = jax.jit(lambda dec, qd, q1, des, K1, K2, p: ctl.torque(dec, qd, q1, des, K1, K2, p,
                                                                        inertia_damping=False))
    r = np.random.default_rng(5)
    p = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float64), plan.study_params(config.Config(), scene).controller)
    for i, (q, qd) in enumerate(zip(*random_arm_states(scene, 4, seed=3))):
        p_i = p._replace(lambda_damping=jnp.float64(i % 2), kinematic_null=jnp.float64(i >= 2))
        dec = decouple(q, qd)
        kin = dec.kin
        R_d = np.asarray(kin.R) @ _rot(r.normal(size=3) * 0.1)
        des = ctl.Desired(p=kin.p + r.normal(size=3) * 0.02, R=jnp.asarray(R_d), v=jnp.asarray(r.normal(size=6) * 0.1),
                          a=jnp.asarray(r.normal(size=6)), q1=jnp.float64(q[0] + 0.1))
        K1, K2 = jnp.asarray([1200.0, 900.0, 1500.0, 80.0, 60.0, 100.0]), jnp.float64(40.0)
        info = law(dec, jnp.asarray(qd), jnp.float64(q[0]), des, K1, K2, p_i)
        tau, tau_cmd, t = ref.torque(q, qd, np.asarray(des.p), R_d, np.asarray(des.v), np.asarray(des.a), float(des.q1),
                                     np.asarray(K1), float(K2), lambda_damping=float(i % 2),
                                     kinematic_null=float(i >= 2))
        for name, a, b in (("Lam", dec.Lam, t["Lam"]), ("mu", dec.mu, t["mu"]), ("Z2", dec.Z2, t["Z2"])):
            np.testing.assert_allclose(a, b, atol=1e-5 * np.abs(b).max(), err_msg=name)
        np.testing.assert_allclose(info.tau_cmd, tau_cmd, atol=1e-5)
        assert np.abs(tau_cmd).max() > 1.0
        if i % 2 == 0:
            np.testing.assert_allclose(law_paper(dec, jnp.asarray(qd), jnp.float64(q[0]), des, K1, K2, p_i).tau_cmd,
                                       tau_cmd, atol=1e-5)
    assert not plan.rollout_spec(config.load(), scene).inertia_damping, "damping: paper compiles the form without Λ1^½"
    assert plan.rollout_spec(config.load(overrides={"controller.damping": "lambda"}), scene).inertia_damping


def _rot(w):
    th = np.linalg.norm(w)
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / th
    return np.eye(3) + np.sin(th) * k + (1 - np.cos(th)) * k @ k


def test_linalg_forms_match_lapack(x64):
    """The fused small-matrix forms the decoupling uses (hicjax.core.linalg) against NumPy's LAPACK and einsum."""
    from hicjax.core import linalg

    r = np.random.default_rng(7)
    for _ in range(3):
        A = r.normal(size=(6, 7))
        z = np.asarray(linalg.cofactors(jnp.asarray(A)))
        np.testing.assert_allclose(z, [(-1) ** i * np.linalg.det(np.delete(A, i, axis=1)) for i in range(7)],
                                   rtol=1e-12, atol=1e-12)
        S = A.T @ A + 0.1 * np.eye(7)
        L = linalg.cholesky(jnp.asarray(S))
        np.testing.assert_allclose(L, np.linalg.cholesky(S), atol=1e-12)
        B = r.normal(size=(7, 3))
        np.testing.assert_allclose(linalg.cho_solve(L, jnp.asarray(B)), np.linalg.solve(S, B), atol=1e-10)
    with pytest.raises(ValueError, match=r"\(n-1, n\)"):
        linalg.cofactors(jnp.zeros((6, 6)))
    # the summed-by-additions products against NumPy's, on the forms the dynamics and the law use
    for subscripts, shapes in (("bxi,bxj->ij", [(8, 3, 7), (8, 3, 7)]), ("mxy,jy->mjx", [(7, 3, 3), (7, 3)]),
                               ("ikx,jkx->ij", [(7, 7, 3), (7, 7, 3)]), ("j,jkx->kx", [(7,), (7, 7, 3)]),
                               ("ji->ij", [(3, 4)]), ("i,i->", [(5,), (5,)])):
        ops = [r.normal(size=s) for s in shapes]
        np.testing.assert_allclose(linalg.einsum(subscripts, *map(jnp.asarray, ops)), np.einsum(subscripts, *ops),
                                   atol=1e-12)
    A, B, v = r.normal(size=(6, 7)), r.normal(size=(7, 3)), r.normal(size=7)
    for x, y in ((A, B), (A, v), (v, B), (v, v)):
        np.testing.assert_allclose(linalg.mm(jnp.asarray(x), jnp.asarray(y)), x @ y, atol=1e-12)
    jaxpr = str(jax.make_jaxpr(linalg.mm)(jnp.asarray(A), jnp.asarray(B)))
    assert "dot_general" not in jaxpr and "reduce_sum" not in jaxpr, "mm must stay elementwise (fusible)"
    with pytest.raises(ValueError, match="does not match shape"):
        linalg.einsum("ij,jk->ik", jnp.zeros((2, 3)), jnp.zeros(3))

