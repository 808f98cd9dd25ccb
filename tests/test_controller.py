"""The hierarchical compliance law in closed loop with MJX: convergence, null-space isolation, and the
independent NumPy reference on native MuJoCo.  (Gradients through whole rollouts: tests/test_gradients.py.)"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hicjax
from hicjax import controller as ctl
from hicjax import baselines, config, dynamics, plan
from hicjax.scene import mjx
from tests.conftest import random_arm_states

PERTURB = np.array([0.15, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])  # [rad] start offset from home


def hold_home(scene):
    kin = dynamics.kinematics(scene, jnp.asarray(scene.q_home))
    return ctl.Desired(p=kin.p, R=kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=jnp.asarray(scene.q_home[0]))


STEPS = 3000  # every closed loop of this module has this length: one compile serves all


def default_params(scene):
    """The default config's controller parameters."""
    return plan.study_params(config.Config(), scene).controller


@pytest.fixture(scope="module")
def closed_loop(scene):
    """Rollout of the law regulating to the home pose; a pure null-space torque J̄2ᵀ f2 of ``tau_null`` [N m]
    acts on the arm from t = 0.5 s.  A jitted f(params, d0, tau_null) -> per-step (|p̃|, |θ̃|, x̃2, q (7,), τ (7,),
    the springs' energy V [J], the work Δqᵀτ_c the law beyond its model terms did over the step [J])."""
    des = hold_home(scene)

    def step(carry, k):
        d, params, tau_null = carry
        q, qd = d.qpos[:7], d.qvel[:7]
        dec = dynamics.decouple(scene, q, qd)
        info = ctl.torque(dec, qd, q[0], des, params.K1g, params.K2g, params, tau_max=jnp.asarray(scene.tau_max))
        f2 = jnp.where(k >= 500, tau_null, 0.0)
        d = d.replace(ctrl=info.tau, qfrc_applied=d.qfrc_applied.at[:7].set(dec.Jbar2[0] * f2))
        d = mjx.step(scene.mx, d)
        e = info.x1_err
        V = 0.5 * jnp.sum(params.K1g * e**2) + 0.5 * params.K2g * info.x2_err**2
        W = (d.qpos[:7] - q) @ (info.tau - dec.kin.g - params.friction_comp * dec.kin.B * qd)
        return (d, params, tau_null), (jnp.linalg.norm(e[:3]), jnp.linalg.norm(e[3:]), info.x2_err, q, info.tau, V, W)

    return jax.jit(lambda params, d0, tau_null: jax.lax.scan(step, (d0, params, jnp.asarray(tau_null, float)),
                                                             jnp.arange(STEPS))[1])


@pytest.fixture(scope="module")
def regulation(scene, closed_loop):
    return closed_loop(default_params(scene), hicjax.init_data(scene, np.array(scene.q_home) + PERTURB), 0.0)


def test_converges_to_a_fixed_pose(regulation):
    """From a perturbed start: < 1 mm and < 0.01 rad within 3 s at the default gains, q1 at its set-point."""
    ep, er, e2, _, _, _, _ = regulation
    assert float(ep[0]) > 0.05 and float(er[0]) > 0.1, "the start should be well off the target"
    assert float(ep[-1]) < 1e-3 and float(er[-1]) < 0.01
    assert abs(float(e2[-1])) < 0.01


def test_constant_gain_regulation_is_passive_at_the_controller_port(regulation):
    """The passivity floor: regulation to a fixed pose at constant gains from the perturbed start (3 s; the
    springs release 30 J).  The controller-port measure max_t [V(t) − V(0) + Σ Δqᵀτ_c] (tank.py) has no
    source of injection here but the zero-order hold of the springs, which the damping outweighs: measured
    0 (the maximum is at t = 0)."""
    V, W = (np.asarray(x, float) for x in regulation[5:])
    W_before = np.concatenate([[0.0], np.cumsum(W)[:-1]])
    measure = np.max(V - V[0] + W_before)
    print(f"spring energy at the start {V[0]:.2f} J, controller-port measure {measure:.2e} J")
    assert V[0] > 1.0 and V[-1] < 1e-3 * V[0], "the springs release their energy"
    assert measure < 1e-4


def test_reference_law_in_closed_loop_on_native_mujoco(scene, regulation):
    """The float64 NumPy law on native MuJoCo (hicjax.baselines) from the same start: the joint trajectory
    of the JAX law on MJX (float32) follows it to 2e-3 rad over the first second, the torques to 0.5 N m."""
    _, _, _, q_jax, tau_jax, _, _ = (np.asarray(x) for x in regulation)
    p = default_params(scene)
    q_ref, tau_ref = baselines.regulate(scene.mj, scene.ids.tcp_site, np.array(scene.q_home) + PERTURB, 1000,
                                        np.asarray(p.K1g, float), float(p.K2g), q_target=np.array(scene.q_home))
    dq, dtau = np.abs(q_ref - q_jax[:1000]).max(), np.abs(tau_ref - tau_jax[:1000]).max()
    print(f"JAX/MJX vs NumPy/native over 1 s: max |Δq| {dq:.2e} rad, max |Δτ| {dtau:.2e} N m")
    assert np.abs(q_ref[-1] - q_ref[0]).max() > 0.1, "the arm moves well off its start"
    assert dq < 2e-3 and dtau < 0.5


@pytest.fixture(scope="module")
def isolation(scene, closed_loop):
    """Main-task disturbance by a 30 N m null-space torque, with and without τ_d."""
    d0 = hicjax.init_data(scene)
    with_td = closed_loop(default_params(scene), d0, 30.0)
    without_td = closed_loop(default_params(scene)._replace(use_tau_d=jnp.float32(0.0)), d0, 30.0)
    kinematic = closed_loop(default_params(scene)._replace(kinematic_null=jnp.float32(1.0)), d0, 30.0)
    return with_td, without_td, kinematic


def test_null_space_torque_moves_q1_not_the_tcp(isolation):
    (ep, er, _, q, _, _, _), _, _ = isolation
    q1 = q[:, 0]
    assert float(jnp.abs(q1[-1] - q1[0])) > 0.1, "the null-space torque should move joint 1"
    # measured (CPU, float32): 0.010 mm and 0.034 mrad at peak while q1 swings 0.86 rad
    assert float(ep.max()) < 1e-4 and float(er.max()) < 5e-4


def test_tau_d_reduces_main_task_disturbance(isolation):
    (ep_on, *_), (ep_off, *_), _ = isolation
    print(f"peak TCP disturbance: with tau_d {float(ep_on.max()) * 1e3:.3f} mm, without {float(ep_off.max()) * 1e3:.3f} mm")
    # measured: 0.010 mm with τ_d, 0.310 mm without
    assert float(ep_off.max()) > 5 * float(ep_on.max())


def test_kinematic_null_space_projection_disturbs_the_main_task(isolation):
    """The ablation in the style of common impedance controllers (kinematic projector, C q̇ instead of τ_d):
    as the external null-space torque swings joint 1 away, the law's own restoring torque Z2ᵀZ2 J2ᵀ f2 is not
    dynamically consistent (Z1 Z2ᵀ ≠ 0) and pushes the TCP off (measured: 72 mm against 0.010 mm)."""
    (ep_on, _, _, q_on, *_), _, (ep_kin, _, _, q_kin, *_) = isolation
    print(f"peak TCP disturbance: decoupled {float(ep_on.max()) * 1e3:.3f} mm, kinematic {float(ep_kin.max()) * 1e3:.3f} mm")
    assert float(jnp.abs(q_kin[-1, 0] - q_kin[0, 0])) > 0.1, "joint 1 still moves"
    assert float(ep_kin.max()) > 5 * float(ep_on.max())


def test_joint_limit_torque_acts_only_near_limits_and_only_in_the_null_space(scene):
    """Zero (exactly) outside the zones; inside, a spring-damper pushing back; the law applies its null-space
    part, which exerts no main-task force (Z1 J̄2ᵀ = 0) and leaves the command unchanged away from limits."""
    params = plan.study_params(config.Config(), scene).controller
    q_lo, q_hi = (jnp.asarray(x, jnp.float32) for x in scene.mj.jnt_range[:7].T)
    kw = dict(tau_max=jnp.asarray(scene.tau_max), x1_err=jnp.zeros(6))

    @jax.jit  # one compile instead of some hundred op-by-op ones
    def evaluate(q, q_near):
        des = ctl.Desired(p=jnp.zeros(3), R=jnp.eye(3), v=jnp.zeros(6), a=jnp.zeros(6), q1=q_near[0])
        out = {"home": ctl.joint_limit_torque(q, jnp.zeros(7), q_lo, q_hi, params),
               "near": ctl.joint_limit_torque(q_near, jnp.zeros(7).at[2].set(0.3), q_lo, q_hi, params)}
        for name, qq in (("near", q_near), ("home", q)):
            dec = dynamics.decouple(scene, qq, jnp.zeros(7))
            out[name + "_with"] = ctl.torque(dec, jnp.zeros(7), qq[0], des, params.K1g, params.K2g, params, q=qq,
                                             q_range=(q_lo, q_hi), **kw).tau_cmd
            out[name + "_without"] = ctl.torque(dec, jnp.zeros(7), qq[0], des, params.K1g, params.K2g, params,
                                                **kw).tau_cmd
            out[name + "_Z1"] = dec.Z1
        return out

    q = jnp.asarray(scene.q_home, jnp.float32)
    q_near = q.at[2].set(q_hi[2] - 0.05)  # 0.15 rad into joint 3's upper zone (joint 3 swivels the elbow)
    r = evaluate(q, q_near)
    tau, V = r["home"]
    assert float(jnp.max(jnp.abs(tau))) == 0.0 and float(V) == 0.0, "home is far from every limit"
    tau, V = r["near"]
    assert float(tau[2]) == pytest.approx(-100.0 * 0.15 - 10.0 * 0.75 * 0.3, rel=1e-4)
    assert float(V) == pytest.approx(0.5 * 100.0 * 0.15**2, rel=1e-4)
    extra = r["near_with"] - r["near_without"]
    assert float(jnp.linalg.norm(extra)) > 1.0, "the null-space part of the push-back is applied"
    assert float(extra[2]) < 0.0, "it pushes joint 3 back"
    np.testing.assert_allclose(r["near_Z1"] @ extra, 0.0, atol=1e-3 * float(jnp.linalg.norm(extra)))
    np.testing.assert_array_equal(r["home_with"], r["home_without"])


def test_decoupling_stays_finite_at_a_singularity_and_is_unchanged_away(scene):
    """float32: the elbow stretched (q4 → the value where σ_min(J1) is least, from home) — the damped decoupling
    and the law stay finite and bounded all the way; at states with ‖z‖ = Π σ_i(J1) ≥ SINGULAR_W (home and
    random states: ≥ 0.026) the gate is exactly 0 and the decoupling is the undamped one (to float32 rounding)."""
    from hicjax import linalg

    params = plan.study_params(config.Config(), scene).controller

    def law(q, qd):
        dec = dynamics.decouple(scene, q, qd)
        w = jnp.linalg.norm(linalg.cofactors(dec.kin.J1))
        des = ctl.Desired(p=dec.kin.p, R=dec.kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=q[0])  # no spring force
        info = ctl.torque(dec, qd, q[0], des, params.K1g, params.K2g, params, tau_max=jnp.asarray(scene.tau_max))
        return w, dec, info.tau_cmd

    law = jax.jit(jax.vmap(law))
    qs = np.tile(np.array(scene.q_home, np.float32), (121, 1))
    qs[:, 3] = np.linspace(-1.2, -0.3, 121)  # through the elbow's singular stretch (least σ_min near −0.45)
    qd = np.random.default_rng(0).uniform(-0.5, 0.5, qs.shape).astype(np.float32)
    q_far, qd_far = random_arm_states(scene, 8, seed=9)  # away from singularities, in the same batch (one compile)
    out = law(jnp.asarray(np.concatenate([qs, q_far]), jnp.float32),
              jnp.asarray(np.concatenate([qd, qd_far]), jnp.float32))
    (w, dec, tau), (w_far, dec_far, _) = (jax.tree_util.tree_map(lambda x: x[part], out)
                                          for part in (slice(None, len(qs)), slice(len(qs), None)))
    assert float(jnp.min(w)) < 0.2 * dynamics.SINGULAR_W, "the sweep reaches well into the damped region"
    for name, x in (("tau", tau), ("Lam", dec.Lam), ("mu", dec.mu), ("Z2", dec.Z2)):
        assert bool(jnp.all(jnp.isfinite(x))), name
    assert tau.dtype == jnp.float32
    assert float(jnp.max(jnp.abs(tau))) < 150.0, "bounded torque (gravity, damping, decoupling; before saturation)"
    # away from singularities: the undamped decoupling (gate 0), Z1 = (J1 M⁻¹ J1ᵀ)⁻¹ J1 M⁻¹ in float64 NumPy from
    # the same M and J1
    assert float(jnp.min(w_far)) > dynamics.SINGULAR_W
    assert float(dynamics.singularity_gate(jnp.float32(dynamics.SINGULAR_W))) == 0.0
    M, J1 = np.asarray(dec_far.kin.M, float), np.asarray(dec_far.kin.J1, float)
    MinvJ1T = np.linalg.solve(M, np.swapaxes(J1, 1, 2))
    Z1 = np.linalg.solve(J1 @ MinvJ1T, np.swapaxes(MinvJ1T, 1, 2))
    np.testing.assert_allclose(dec_far.Z1, Z1, rtol=1e-4, atol=5e-5)  # float32 rounding of the law's own solves
