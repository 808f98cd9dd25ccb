"""The hierarchical compliance law in closed loop with MJX: convergence, null-space isolation, and the
independent NumPy reference on native MuJoCo.  (Gradients through whole rollouts: tests/test_gradients.py.)"""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hicjax
from hicjax.core import config
from hicjax.sim import dynamics, sensing
from hicjax.sim.scene import mjx
from hicjax.control import controller as ctl, reference, robot
from hicjax.cycle import plan
from tests.conftest import random_arm_states


PERTURB = np.array([0.15, -0.1, 0.1, 0.1, -0.1, 0.1, 0.1])  # [rad] start offset from home


def hold_home(scene):
    kin = dynamics.kinematics(scene, jnp.asarray(scene.q_home))
    return ctl.Desired(p=kin.p, R=kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=jnp.asarray(scene.q_home[0]))


STEPS = 3000  # every closed loop of this module has this length: one compile serves all
OBSERVER_GAIN = 100.0  # [1/s] the momentum observer run beside the law


class Loop(NamedTuple):
    """Per-step record of a closed loop (STEPS,) each."""

    ep: jax.Array  # |p̃| [m]
    er: jax.Array  # |θ̃| [rad]
    e2: jax.Array  # x̃2 [rad]
    q: jax.Array  # (STEPS, 7) [rad]
    tau: jax.Array  # (STEPS, 7) commanded torque [N m]
    V: jax.Array  # the springs' energy [J]
    W: jax.Array  # the work Δqᵀτ_c of the law beyond its model terms over the step [J]
    r: jax.Array  # (STEPS, 7) the momentum observer's external-torque estimate at the step's start [N m]
    tau_ext: jax.Array  # (STEPS, 7) the external torque applied [N m]


def default_params(scene):
    """The default config's controller parameters."""
    return plan.study_params(config.Config(), scene).controller


@pytest.fixture(scope="module")
def closed_loop(scene):
    """Rollout of the law regulating to the home pose; a pure null-space torque J̄2ᵀ f2 of ``tau_null`` [N m]
    acts on the arm from t = 0.5 s, and the momentum observer (sensing.observer_estimate, observer_integrate)
    estimates it from the commanded torque.  A jitted f(params, d0, tau_null) -> Loop."""
    des = hold_home(scene)
    dt = float(scene.mj.opt.timestep)

    def step(carry, k):
        d, obs, params, tau_null = carry
        q, qd = d.qpos[:7], d.qvel[:7]
        dec = dynamics.decouple(scene, q, qd)
        info = ctl.torque(dec, qd, q[0], des, params.K1g, params.K2g, params)
        tau, _ = robot.saturate(info.tau_cmd, jnp.asarray(scene.tau_max))
        tau_ext = dec.Jbar2[0] * jnp.where(k >= 500, tau_null, 0.0)
        obs = sensing.observer_estimate(obs, dec.kin, qd, OBSERVER_GAIN)  # τ_ext over the steps so far
        obs = sensing.observer_integrate(obs, dec, qd, tau, dt)  # the torque applied over the coming step
        d = mjx.step(scene.mx, d.replace(ctrl=tau, qfrc_applied=d.qfrc_applied.at[:7].set(tau_ext)))
        e = info.x1_err
        V = 0.5 * jnp.sum(params.K1g * e**2) + 0.5 * params.K2g * info.x2_err**2
        W = (d.qpos[:7] - q) @ (tau - dec.kin.g - params.friction_comp * dec.kin.B * qd)
        return (d, obs, params, tau_null), Loop(jnp.linalg.norm(e[:3]), jnp.linalg.norm(e[3:]), info.x2_err, q,
                                                tau, V, W, obs.r, tau_ext)

    def run(params, d0, tau_null):
        obs0 = sensing.observer_init(dynamics.decouple(scene, d0.qpos[:7], d0.qvel[:7]), d0.qvel[:7])
        return jax.lax.scan(step, (d0, obs0, params, jnp.asarray(tau_null, float)), jnp.arange(STEPS))[1]

    return jax.jit(run)


@pytest.fixture(scope="module")
def regulation(scene, closed_loop):
    return closed_loop(default_params(scene), hicjax.init_data(scene, np.array(scene.q_home) + PERTURB), 0.0)


def test_converges_to_a_fixed_pose(regulation):
    """From a perturbed start: < 1 mm and < 0.01 rad within 3 s at the default gains, q1 at its set-point."""
    ep, er, e2 = regulation.ep, regulation.er, regulation.e2
    assert float(ep[0]) > 0.05 and float(er[0]) > 0.1, "the start should be well off the target"
    assert float(ep[-1]) < 1e-3 and float(er[-1]) < 0.01
    assert abs(float(e2[-1])) < 0.01


def test_constant_gain_regulation_is_passive_at_the_controller_port(regulation):
    """The passivity floor: regulation to a fixed pose at constant gains from the perturbed start (3 s; the
    springs release 30 J).  The controller-port measure max_t [V(t) − V(0) + Σ Δqᵀτ_c] (tank.py) has no
    source of injection here but the zero-order hold of the springs, which the damping outweighs: measured
    0 (the maximum is at t = 0)."""
    V, W = (np.asarray(x, float) for x in (regulation.V, regulation.W))
    W_before = np.concatenate([[0.0], np.cumsum(W)[:-1]])
    measure = np.max(V - V[0] + W_before)
    print(f"spring energy at the start {V[0]:.2f} J, controller-port measure {measure:.2e} J")
    assert V[0] > 1.0 and V[-1] < 1e-3 * V[0], "the springs release their energy"
    assert measure < 1e-4


def test_reference_law_in_closed_loop_on_native_mujoco(scene, regulation):
    """The float64 NumPy law on native MuJoCo (hicjax.control.reference) from the same start: the joint trajectory
    of the JAX law on MJX (float32) follows it to 2e-3 rad over the first second, the torques to 0.5 N m."""
    q_jax, tau_jax = np.asarray(regulation.q), np.asarray(regulation.tau)
    p = default_params(scene)
    q_ref, tau_ref = reference.regulate(scene.mj, scene.ids.tcp_site, np.array(scene.q_home) + PERTURB, 1000,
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
    ep, er, q = isolation[0].ep, isolation[0].er, isolation[0].q
    q1 = q[:, 0]
    assert float(jnp.abs(q1[-1] - q1[0])) > 0.1, "the null-space torque should move joint 1"
    # measured (CPU, float32): 0.010 mm and 0.034 mrad at peak while q1 swings 0.86 rad
    assert float(ep.max()) < 1e-4 and float(er.max()) < 5e-4


def test_tau_d_reduces_main_task_disturbance(isolation):
    ep_on, ep_off = isolation[0].ep, isolation[1].ep
    print(f"peak TCP disturbance: with tau_d {float(ep_on.max()) * 1e3:.3f} mm, without {float(ep_off.max()) * 1e3:.3f} mm")
    # measured: 0.010 mm with τ_d, 0.310 mm without
    assert float(ep_off.max()) > 5 * float(ep_on.max())


def test_kinematic_null_space_projection_disturbs_the_main_task(isolation):
    """The ablation in the style of common impedance controllers (kinematic projector, C q̇ instead of τ_d):
    as the external null-space torque swings joint 1 away, the law's own restoring torque Z2ᵀZ2 J2ᵀ f2 is not
    dynamically consistent (Z1 Z2ᵀ ≠ 0) and pushes the TCP off (measured: 72 mm against 0.010 mm)."""
    ep_on, ep_kin, q_kin = isolation[0].ep, isolation[2].ep, isolation[2].q
    print(f"peak TCP disturbance: decoupled {float(ep_on.max()) * 1e3:.3f} mm, kinematic {float(ep_kin.max()) * 1e3:.3f} mm")
    assert float(jnp.abs(q_kin[-1, 0] - q_kin[0, 0])) > 0.1, "joint 1 still moves"
    assert float(ep_kin.max()) > 5 * float(ep_on.max())


def test_momentum_observer_estimates_the_null_space_push(regulation, isolation):
    """The momentum observer run beside the law (gain 100 /s): from rest, the 30 N m null-space push J̄2ᵀ f2
    switched on at t = 0.5 s is estimated to 0.05 N m once the arm has settled, and not at once; during the
    regulation from the perturbed start (no external torque; saturated torques, the arm releases 30 J) it reads
    no push.  Measured: 3e-4 N m at the end, 2.7 N m 20 ms after the onset, at most 0.14 N m during the
    regulation (the momentum of a cycle against the integral through it read 10.8 N m there)."""
    push = isolation[0]
    r, tau_ext = np.asarray(push.r), np.asarray(push.tau_ext)
    end_err = np.abs(r[-1] - tau_ext[-1]).max()
    lag = np.abs(r[520] - tau_ext[520]).max()
    false_push = np.abs(np.asarray(regulation.r)).max()
    print(f"|r − τ_ext| at the end {end_err:.2e} N m, 20 ms after the onset {lag:.2f} N m; "
          f"|r| during the regulation {false_push:.2e} N m")
    assert np.abs(tau_ext[-1]).max() > 5.0, "the push acts on the arm"
    assert np.abs(r[:500]).max() < 0.05, "nothing to estimate before the push"
    assert end_err < 0.05
    assert lag > 0.5, "it converges over time, not at once"
    assert false_push < 0.5


@pytest.fixture(scope="module")
def law_at(scene):
    """The law at a batch of states, one compile for the module: f(q (n, 7), q̇ (n, 7)) -> dict of
    w = ‖cofactors(J1)‖ (the singularity measure), the Decoupled terms, and the commanded torque with the
    desired pose at the current one (no spring force), without (tau) and with (tau_lim) the joint-limit
    push-back, and the push-back itself (jl: τ_lim (7,), its potential V [J])."""
    from hicjax.core import linalg

    params = plan.study_params(config.Config(), scene).controller
    q_lo, q_hi = (jnp.asarray(x, jnp.float32) for x in scene.mj.jnt_range[:7].T)

    def law(q, qd):
        dec = dynamics.decouple(scene, q, qd)
        des = ctl.Desired(p=dec.kin.p, R=dec.kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=q[0])
        torque = lambda **kw: ctl.torque(dec, qd, q[0], des, params.K1g, params.K2g, params, **kw).tau_cmd
        return {"w": jnp.linalg.norm(linalg.cofactors(dec.kin.J1)), "dec": dec, "tau": torque(),
                "tau_lim": torque(q=q, q_range=(q_lo, q_hi)),
                "jl": ctl.joint_limit_torque(q, qd, q_lo, q_hi, params)}

    law = jax.jit(jax.vmap(law))
    return lambda q, qd: law(jnp.asarray(q, jnp.float32), jnp.asarray(qd, jnp.float32))


def _part(out, part):
    return jax.tree_util.tree_map(lambda x: x[part], out)


@pytest.mark.quick  # the law at single states; the closed-loop tests above compile a loop of their own
def test_joint_limit_torque_acts_only_near_limits_and_only_in_the_null_space(scene, law_at):
    """Zero (exactly) outside the zones; inside, a spring-damper pushing back; the law applies its null-space
    part, which exerts no main-task force (Z1 J̄2ᵀ = 0) and leaves the command unchanged away from limits."""
    q_hi = scene.mj.jnt_range[:7, 1]
    home = np.array(scene.q_home, np.float32)
    near = home.copy()
    near[2] = q_hi[2] - 0.05  # 0.15 rad into joint 3's upper zone (joint 3 swivels the elbow)
    qd_near = np.zeros(7, np.float32)
    qd_near[2] = 0.3  # [rad/s] moving further in
    r_home, r_near = (_part(law_at(np.stack([home, near]), np.stack([np.zeros(7, np.float32), qd_near])), i)
                      for i in (0, 1))
    tau_k, tau_b, V = r_home["jl"]
    assert float(jnp.max(jnp.abs(tau_k + tau_b))) == 0.0 and float(V) == 0.0, "home is far from every limit"
    tau_k, tau_b, V = r_near["jl"]
    assert float(tau_k[2]) == pytest.approx(-100.0 * 0.15, rel=1e-4)
    assert float(tau_b[2]) == pytest.approx(-10.0 * 0.75 * 0.3, rel=1e-4)
    assert float(V) == pytest.approx(0.5 * 100.0 * 0.15**2, rel=1e-4)
    extra = r_near["tau_lim"] - r_near["tau"]
    assert float(jnp.linalg.norm(extra)) > 1.0, "the null-space part of the push-back is applied"
    assert float(extra[2]) < 0.0, "it pushes joint 3 back"
    np.testing.assert_allclose(r_near["dec"].Z1 @ extra, 0.0, atol=1e-3 * float(jnp.linalg.norm(extra)))
    np.testing.assert_array_equal(r_home["tau_lim"], r_home["tau"])


@pytest.mark.quick
def test_the_passive_reference_is_its_springs_and_its_dampers_with_the_joint_limit_zone(scene):
    """The tank books the law's passive reference as springs (their energy in V_c) and dampers (their work W booked):
    passive_reference − g − B q̇_f = tau_spring + tau_damp, exactly, also inside a joint-limit zone, where the zone's
    damping acts on the filtered velocity — here opposite to the arm's, as after a reversal, so it pushes the arm
    (the booking pays such work from the tank).  Before 2026-12-22 tau_damp left the zone's damping out, so its
    injection was in no book."""
    params = plan.study_params(config.Config(), scene).controller
    q_lo, q_hi = (jnp.asarray(x, jnp.float32) for x in scene.mj.jnt_range[:7].T)
    q = jnp.asarray(scene.q_home, jnp.float32).at[2].set(q_hi[2] - 0.05)  # 0.15 rad into joint 3's zone
    qd = jnp.zeros(7, jnp.float32).at[2].set(0.3)
    qd_f = jnp.zeros(7, jnp.float32).at[2].set(-0.2)  # the filter still remembers the motion out of the zone
    dec = dynamics.decouple(scene, q, qd)
    des = ctl.Desired(p=dec.kin.p + 0.01, R=dec.kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=q[0] + 0.1)
    info = jax.jit(lambda: ctl.torque(dec, qd, q[0], des, params.K1g, params.K2g, params, qd_damping=qd_f, q=q,
                                      q_range=(q_lo, q_hi)))()
    ref = ctl.passive_reference(info) - dec.kin.g - params.friction_comp * dec.kin.B * qd_f
    np.testing.assert_allclose(ref, info.tau_spring + info.tau_damp, atol=2e-4)
    tau_k, tau_b, _ = ctl.joint_limit_torque(q, qd_f, q_lo, q_hi, params)
    assert float(tau_b[2]) > 0.5 and float(tau_b[2] * qd[2]) > 0.0, "the zone's damping pushes the arm along"


@pytest.mark.quick  # the law at single states; the closed-loop tests above compile a loop of their own
def test_decoupling_stays_finite_at_a_singularity_and_is_unchanged_away(scene, law_at):
    """float32: the elbow stretched (q4 → the value where σ_min(J1) is least, from home) — the damped decoupling
    and the law stay finite and bounded all the way; at states with ‖z‖ = Π σ_i(J1) ≥ SINGULAR_W (home and
    random states: ≥ 0.026) the gate is exactly 0 and the decoupling is the undamped one (to float32 rounding)."""
    qs = np.tile(np.array(scene.q_home, np.float32), (121, 1))
    qs[:, 3] = np.linspace(-1.2, -0.3, 121)  # through the elbow's singular stretch (least σ_min near −0.45)
    qd = np.random.default_rng(0).uniform(-0.5, 0.5, qs.shape).astype(np.float32)
    q_far, qd_far = random_arm_states(scene, 8, seed=9)  # away from singularities, in the same batch (one compile)
    out = law_at(np.concatenate([qs, q_far]), np.concatenate([qd, qd_far]))
    sweep, far = _part(out, slice(None, len(qs))), _part(out, slice(len(qs), None))
    w, dec, tau = sweep["w"], sweep["dec"], sweep["tau"]
    assert float(jnp.min(w)) < 0.2 * dynamics.SINGULAR_W, "the sweep reaches well into the damped region"
    for name, x in (("tau", tau), ("Lam", dec.Lam), ("mu", dec.mu), ("Z2", dec.Z2)):
        assert bool(jnp.all(jnp.isfinite(x))), name
    assert tau.dtype == jnp.float32
    assert float(jnp.max(jnp.abs(tau))) < 150.0, "bounded torque (gravity, damping, decoupling; before saturation)"
    # away from singularities: the undamped decoupling (gate 0), Z1 = (J1 M⁻¹ J1ᵀ)⁻¹ J1 M⁻¹ in float64 NumPy from
    # the same M and J1
    assert float(jnp.min(far["w"])) > dynamics.SINGULAR_W
    assert float(dynamics.singularity_gate(jnp.float32(dynamics.SINGULAR_W))) == 0.0
    M, J1 = np.asarray(far["dec"].kin.M, float), np.asarray(far["dec"].kin.J1, float)
    MinvJ1T = np.linalg.solve(M, np.swapaxes(J1, 1, 2))
    Z1 = np.linalg.solve(J1 @ MinvJ1T, np.swapaxes(MinvJ1T, 1, 2))
    np.testing.assert_allclose(far["dec"].Z1, Z1, rtol=1e-4, atol=5e-5)  # float32 rounding of the law's own solves


@pytest.mark.quick  # the law at single states; the closed-loop tests above compile a loop of their own
def test_derivatives_are_finite_at_a_free_axis(scene):
    """K1 = 0, K2 = 0 (guiding with no stiffness filter; the literal, hard-switching and per-mode variants reach
    it): the law's derivatives in the stiffness are finite (the damping takes √(K + ε), not √K, whose
    derivative is infinite at 0), for the paper's damping rule and the Λ-scaled one alike; so are the √k
    filter's at K = 0."""
    from hicjax.control import stiffness

    params = default_params(scene)
    q, qd = jnp.asarray(scene.q_home), jnp.full(7, 0.1)
    dec = dynamics.decouple(scene, q, qd)
    des = ctl.Desired(p=dec.kin.p + 0.01, R=dec.kin.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=q[0] + 0.1)

    def total(K1, K2, lam):
        p = params._replace(lambda_damping=lam)
        return jnp.sum(ctl.torque(dec, qd, q[0], des, K1, K2, p, inertia_damping=True).tau_cmd ** 2)

    grad = jax.jit(jax.grad(total, argnums=(0, 1)))
    for lam in (0.0, 1.0):
        g1, g2 = grad(jnp.zeros(6), jnp.float32(0.0), jnp.float32(lam))
        assert np.all(np.isfinite(np.asarray(g1))) and np.isfinite(float(g2)), lam
        assert float(jnp.max(jnp.abs(g1))) > 0.0, "the stiffness does enter"
    dK = jax.grad(lambda K: stiffness.filtered(K, jnp.float32(0.0), jnp.float32(0.01), jnp.float32(0.1), 1e-3),
                  argnums=0)
    assert np.isfinite(float(dK(jnp.float32(0.0))))
