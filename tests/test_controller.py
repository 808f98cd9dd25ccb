"""The hierarchical compliance law in closed loop with MJX: convergence, null-space isolation, gradients."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hicjax
from hicjax import controller as ctl
from hicjax import dynamics
from hicjax.scene import mjx

PERTURB = np.array([0.15, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])  # [rad] start offset from home


def hold_home(scene):
    kin = dynamics.kinematics(scene, jnp.asarray(scene.q_home))
    return ctl.Desired(p=kin.p, R=kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=jnp.asarray(scene.q_home[0]))


def closed_loop(scene, steps, tau_null=0.0):
    """Rollout of the law regulating to the home pose; an optional pure null-space torque J̄2ᵀ f2 [N m]
    acts on the arm from t = 0.5 s.  Returns a jitted f(params, d0) -> per-step (|p̃|, |θ̃|, x̃2, q1)."""
    des = hold_home(scene)

    def step(carry, k):
        d, params = carry
        q, qd = d.qpos[:7], d.qvel[:7]
        dec = dynamics.decouple(scene, q, qd)
        info = ctl.torque(dec, qd, q[0], des, params.K1g, params.K2g, params)
        f2 = jnp.where(k >= 500, tau_null, 0.0)
        d = d.replace(ctrl=info.tau, qfrc_applied=d.qfrc_applied.at[:7].set(dec.Jbar2[0] * f2))
        d = mjx.step(scene.mx, d)
        e = info.x1_err
        return (d, params), (jnp.linalg.norm(e[:3]), jnp.linalg.norm(e[3:]), info.x2_err, q[0])

    return jax.jit(lambda params, d0: jax.lax.scan(step, (d0, params), jnp.arange(steps))[1])


def test_converges_to_a_fixed_pose(scene):
    """From a perturbed start: < 1 mm and < 0.01 rad within 3 s at the default gains, q1 at its set-point."""
    run = closed_loop(scene, 3000)
    ep, er, e2, _ = run(ctl.default_params(), hicjax.init_data(scene, np.array(scene.q_home) + PERTURB))
    assert float(ep[0]) > 0.05 and float(er[0]) > 0.1, "the start should be well off the target"
    assert float(ep[-1]) < 1e-3 and float(er[-1]) < 0.01
    assert abs(float(e2[-1])) < 0.01


@pytest.fixture(scope="module")
def isolation(scene):
    """Main-task disturbance by a 30 N m null-space torque, with and without τ_d."""
    run = closed_loop(scene, 2000, tau_null=30.0)
    d0 = hicjax.init_data(scene)
    with_td = run(ctl.default_params(), d0)
    without_td = run(ctl.default_params()._replace(use_tau_d=jnp.float32(0.0)), d0)
    return with_td, without_td


def test_null_space_torque_moves_q1_not_the_tcp(isolation):
    (ep, er, _, q1), _ = isolation
    assert float(jnp.abs(q1[-1] - q1[0])) > 0.1, "the null-space torque should move joint 1"
    # measured (CPU, float32): 0.010 mm and 0.034 mrad at peak while q1 swings 0.86 rad
    assert float(ep.max()) < 1e-4 and float(er.max()) < 5e-4


def test_tau_d_reduces_main_task_disturbance(isolation):
    (ep_on, _, _, _), (ep_off, _, _, _) = isolation
    print(f"peak TCP disturbance: with tau_d {float(ep_on.max()) * 1e3:.3f} mm, without {float(ep_off.max()) * 1e3:.3f} mm")
    # measured: 0.010 mm with τ_d, 0.310 mm without
    assert float(ep_off.max()) > 5 * float(ep_on.max())


def test_rollout_gradient_matches_finite_differences():
    """d/d(K1 scale, K2 scale) of Σ|x̃|² over a 0.1 s closed loop, reverse mode vs float64 central FD."""
    with jax.enable_x64(True):
        scene = hicjax.load_scene()
        des = hold_home(scene)
        d0 = hicjax.init_data(scene, np.array(scene.q_home) + 0.3 * PERTURB)

        def cost(scales):
            p = ctl.default_params()
            p = p._replace(K1g=p.K1g.astype(jnp.float64) * scales[0], K2g=p.K2g.astype(jnp.float64) * scales[1])

            def step(d, _):
                q, qd = d.qpos[:7], d.qvel[:7]
                info = ctl.torque(dynamics.decouple(scene, q, qd), qd, q[0], des, p.K1g, p.K2g, p)
                return mjx.step(scene.mx, d.replace(ctrl=info.tau)), jnp.sum(info.x1_err**2) + info.x2_err**2

            return jnp.sum(jax.lax.scan(step, d0, None, length=100)[1])

        s0 = jnp.array([1.0, 1.0])
        g = jax.jit(jax.grad(cost))(s0)
        c = jax.jit(cost)
        h = 1e-5
        fd = np.array([(c(s0 + h * e) - c(s0 - h * e)) / (2 * h) for e in np.eye(2)])
        assert np.all(np.isfinite(g)) and np.all(np.abs(fd) > 1e-6)
        np.testing.assert_allclose(g, fd, rtol=1e-4)
