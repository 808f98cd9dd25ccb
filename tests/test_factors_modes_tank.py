"""b(s), the weighting factors, Algorithm 1's modes, min-jerk and the energy tank (no simulation)."""


import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hicjax.core import so3
from hicjax.control import factors as fa, modes, stiffness as st, tank

pytestmark = pytest.mark.quick

FP = fa.FactorParams(p=jnp.float32(6.0), p_scale=jnp.ones(5, jnp.float32), r_h=jnp.float32(0.1), r_b=jnp.float32(0.15), r_p=jnp.float32(0.09),
                     x_top=jnp.float32(0.06), x_bottom=jnp.float32(-0.06), f_0=jnp.float32(12.0),
                     tau_0=jnp.float32(4.0), f_lead=jnp.float32(0.0))
TH = fa.Thresholds(a_ht=0.5, a_pt=0.5, a_ft=0.5, a_nt=0.5, a_bt=0.5, eps=0.05)

# recovery as one min-jerk to the path point, never restarted (modes.approach_speed = replan_error = 0)
OLD_RECOVERY = dict(approach_speed=jnp.float32(0.0), approach_clearance=jnp.float32(0.0), recovery_speed=jnp.float32(0.1),
                    replan_error=jnp.float32(0.0), descent_gate=jnp.float32(0.0))


def test_basic_function_values():
    p = 6.0
    assert float(fa.basic(0.0, p)) == 1.0
    assert float(fa.basic(1.0, p)) == pytest.approx(0.5)
    assert float(fa.basic(1e6, p)) == pytest.approx(0.0, abs=1e-30)
    assert float(fa.basic(jnp.inf, p)) == 0.0
    assert float(fa.basic(-3.0, p)) == 1.0
    assert float(fa.basic(2.0, p)) == pytest.approx(1 / 65)
    s = jnp.linspace(0.0, 5.0, 501)
    assert bool(jnp.all(jnp.diff(fa.basic(s, p)) <= 0)), "monotone non-increasing"


@pytest.mark.parametrize("s", [-1.0, 0.0, 1e-20, 1e-3, 0.5, 1.0, 2.0, 1e3, 1e30])
def test_basic_function_gradients_are_finite(s):
    gs, gp = jax.grad(fa.basic, argnums=(0, 1))(jnp.float32(s), jnp.float32(6.0))
    assert np.isfinite(gs) and np.isfinite(gp)
    if s == 1.0:
        assert float(gs) == pytest.approx(-1.5)  # −p s^(p−1)/(1+s^p)² = −6/4
        assert float(gp) == pytest.approx(0.0, abs=1e-7)  # ln 1 = 0


def test_per_factor_exponents_keep_the_family():
    """Factor i uses b(s) with exponent p·p_scale[i]: each stays 1 at s = 0, 0.5 at its threshold, monotone and
    → 0 (or → 1 for the 1 − b factors); only the factor whose multiple changed changes its steepness."""
    scale = jnp.array([0.4, 1.0, 2.0, 1.0, 0.7], jnp.float32)
    fp = FP._replace(p_scale=scale)
    d = jnp.linspace(0.0, 2.0, 401)
    for f, thr, i in ((lambda x: fa.a_h(x, fp), 0.1, 0), (lambda x: fa.a_b(x, fp), 0.15, 4),
                      (lambda x: 1.0 - fa.a_f(x * 120.0, fp), 0.1, 2)):  # a_f(f) = 1 − b(f/f_0), f_0 = 12 N
        y = jax.vmap(f)(d)
        assert float(y[0]) == 1.0 and bool(jnp.all(jnp.diff(y) <= 0)), "b(0) = 1, non-increasing"
        assert float(f(jnp.float32(thr))) == pytest.approx(0.5, abs=1e-6)
        assert float(f(jnp.float32(1e4))) < 1e-6, "b → 0"
        s2 = 2.0  # at twice the threshold b = 1/(1 + 2^(p·scale))
        assert float(f(jnp.float32(s2 * thr))) == pytest.approx(1.0 / (1.0 + 2.0 ** (6.0 * float(scale[i]))), rel=1e-4)
    assert float(fa.a_p(jnp.array([0.0, 0.18, 0.0]), fp)) == pytest.approx(float(fa.a_p(jnp.array([0.0, 0.18, 0.0]), FP)))
    g = jax.grad(lambda sc: fa.a_h(jnp.float32(0.2), FP._replace(p_scale=sc)))(jnp.ones(5, jnp.float32))
    assert float(g[0]) < 0 and bool(jnp.all(g[1:] == 0)), "a_h depends on its own exponent only"


def test_factors_on_constructed_geometry():
    assert float(fa.a_h(jnp.float32(0.1), FP)) == pytest.approx(0.5)  # hand at r_h
    assert float(fa.a_h(jnp.float32(0.5), FP)) < 1e-4
    assert float(fa.a_b(jnp.float32(0.15), FP)) == pytest.approx(0.5)
    assert float(fa.a_p(jnp.zeros(3), FP)) == pytest.approx(1.0)  # on the axis at mid-height
    assert float(fa.a_p(jnp.array([0.0, 0.09, 0.0]), FP)) == pytest.approx(0.5)  # on the cylinder's wall
    assert float(fa.a_p(jnp.array([0.06, 0.0, 0.0]), FP)) == pytest.approx(0.5)  # at the top face
    assert float(fa.a_p(jnp.array([0.0, 0.0, 0.3]), FP)) < 1e-3  # far above the neck
    assert float(fa.a_f(jnp.float32(12.0), FP)) == pytest.approx(0.5)
    assert float(fa.a_f(jnp.float32(-2.0), FP)) == 0.0  # pulling: no contact
    r = np.random.default_rng(0)
    J1 = jnp.asarray(r.normal(size=(6, 7)), jnp.float32)
    F = jnp.asarray(r.normal(size=6) * 10, jnp.float32)
    assert float(fa.a_n(J1.T @ F, J1, F, FP)) < 1e-6, "a wrench at the TCP alone is no null-space contact"
    tau_n = jnp.zeros(7).at[2].set(4.0)
    assert float(fa.a_n(J1.T @ F + tau_n, J1, F, FP)) == pytest.approx(0.5, abs=1e-5)


def test_factor_gradients_in_thresholds_and_p():
    def total(fp):
        f = fa.factors(jnp.float32(0.08), jnp.float32(0.2), jnp.array([0.01, 0.0, 0.06]), jnp.float32(10.0),
                       jnp.float32(-40.0), jnp.ones(7), jnp.eye(6, 7), jnp.zeros(6), fp)
        return sum(f)

    fp = FP._replace(f_lead=jnp.float32(0.02))  # a_f reads 10 − 0.02 · 40 = 9.2 N
    assert float(fa.factors(jnp.float32(0.08), jnp.float32(0.2), jnp.zeros(3), jnp.float32(10.0), jnp.float32(-40.0),
                            jnp.ones(7), jnp.eye(6, 7), jnp.zeros(6), fp).a_f) == pytest.approx(float(fa.a_f(9.2, FP)))
    g = jax.grad(total)(fp)
    for name in ("f_0", "r_h", "tau_0", "p", "f_lead"):  # against central differences in float32 (h = 1e-3 relative)
        x = float(getattr(fp, name))
        h = 1e-3 * x
        fd = (float(total(fp._replace(**{name: jnp.float32(x + h)})))
              - float(total(fp._replace(**{name: jnp.float32(x - h)})))) / (2 * h)
        assert float(getattr(g, name)) == pytest.approx(fd, rel=2e-2, abs=1e-3), name
    assert abs(float(g.f_0)) > 1e-3 and abs(float(g.p)) > 1e-3, "the parameters do enter"


def test_stiffness_laws():
    K1g, K2g = jnp.full(6, 1000.0), jnp.float32(50.0)
    at_neck = fa.Factors(a_h=0.0, a_p=1.0, a_f=0.25, a_n=0.0, a_b=0.0)
    K1, K2 = st.schedule(at_neck, K1g, K2g, paper_law=0.0)
    np.testing.assert_allclose(K1, 750.0)
    assert float(K2) == 50.0
    K1p, _ = st.schedule(at_neck, K1g, K2g, paper_law=1.0)
    np.testing.assert_allclose(K1p, 0.0, err_msg="the printed law is soft whenever the probe is at the neck")
    grasped = fa.Factors(a_h=1.0, a_p=1.0, a_f=0.0, a_n=1.0, a_b=1.0)
    K1, K2 = st.schedule(grasped, K1g, K2g, 0.0)
    np.testing.assert_allclose(K1, 0.0)
    np.testing.assert_allclose(K2, 0.0)
    hard = st.switched(fa.Factors(a_h=0.4, a_p=0.6, a_f=0.2, a_n=0.7, a_b=0.1), TH, 1.0)
    assert tuple(float(x) for x in hard) == (0.0, 1.0, 0.0, 1.0, 0.0)


def _f(a_h=0.0, a_p=0.0, a_f=0.0, a_n=0.0, a_b=0.0):
    return fa.Factors(*(jnp.float32(x) for x in (a_h, a_p, a_f, a_n, a_b)))


def test_mode_truth_table():
    S = modes
    cases = [
        # (factors, ‖x̃‖, has trajectory) -> mode
        (_f(a_h=0.9, a_p=1, a_f=1, a_n=1, a_b=1), 0.0, True, S.GUIDING),  # guiding beats everything
        (_f(a_h=0.9), 1.0, False, S.GUIDING),
        (_f(a_p=1, a_f=1), 0.0, False, S.WAITING),  # no trajectory
        (_f(a_p=1), 0.01, True, S.SCANNING),  # on track near the neck
        (_f(a_f=0.9), 1.0, True, S.SCANNING),  # in contact, far off track
        (_f(a_p=1, a_b=0.9), 0.01, True, S.AVOIDING),
        (_f(a_p=1, a_b=0.9, a_n=0.9), 0.01, True, S.CONTACTING),
        (_f(a_p=1, a_n=0.9), 0.01, True, S.SCANNING),  # null-space force without the doctor near
        (_f(a_p=1), 0.2, True, S.RECOVERY),  # near the neck but off track, no contact
        (_f(a_p=0.1), 0.01, True, S.RECOVERY),  # on track but not at the neck
        (_f(a_b=0.9, a_n=0.9), 0.5, True, S.RECOVERY),  # doctor contact while off task: recovery
    ]
    got = {int(modes.select(f, TH, jnp.float32(e), jnp.bool_(h))) for f, e, h, _ in cases}
    assert got == set(range(6)), "all six modes are reached"
    for f, e, h, want in cases:
        assert int(modes.select(f, TH, jnp.float32(e), jnp.bool_(h))) == want, (f, e, h)
    # an unfinished recovery is not cut short by the task modes, but guiding and waiting still take over
    for f, e, h, want in cases:
        during = int(modes.select(f, TH, jnp.float32(e), jnp.bool_(h), jnp.bool_(True)))
        assert during == (want if want in (S.GUIDING, S.WAITING) else S.RECOVERY), (f, e, h)


def test_both_readings_of_the_task_test_on_a_truth_table():
    """A = ‖x̃‖ < ε, B = a_p > a_pt, C = a_f > a_ft, with a trajectory, no hand: the task test decides scanning
    against recovery.  (A∧B)∨C (C's precedence, the default) and A∧(B∨C) differ exactly when the probe presses
    off track (¬A∧C): on task in the first reading, recovery in the second."""
    import itertools

    for A, B, C in itertools.product([False, True], repeat=3):
        f = _f(a_p=1.0 if B else 0.1, a_f=0.9 if C else 0.0)
        err = jnp.float32(0.01 if A else 0.5)
        c_prec = int(modes.select(f, TH, err, jnp.bool_(True)))
        grouped = int(modes.select(f, TH, err, jnp.bool_(True), or_grouped=1.0))
        assert (c_prec == modes.SCANNING) == ((A and B) or C), (A, B, C)
        assert (grouped == modes.SCANNING) == (A and (B or C)), (A, B, C)
        assert {c_prec, grouped} <= {modes.SCANNING, modes.RECOVERY}
        assert (c_prec != grouped) == ((not A) and C), "they differ only when pressing off track"


def test_per_mode_impedance_and_the_a_n_ablation():
    """The prior-work baseline's fixed impedance per mode: its scanning modes soften every axis of K1 by the
    1 − a_f(f*) the default law settles at on the target force f*, from the rollout's own factor parameters (a
    tuned f_0 moves it); and K2 without the a_n drop."""
    K1g, K2g = jnp.array([1500.0] * 3 + [100.0] * 3), jnp.float32(50.0)
    pm = st.PerMode(jnp.float32(1.0), *(jnp.asarray(x, jnp.float32) for x in st.mode_table()), f_scan=jnp.float32(10.0))
    K1, K2 = st.mode_stiffness(jnp.int32(modes.GUIDING), pm, K1g, K2g, FP)
    assert float(jnp.max(K1)) == 0.0 and float(K2) == 0.0, "guiding: free"
    for fp in (FP, FP._replace(f_0=jnp.float32(9.0))):
        scale = 1.0 - float(fa.a_f(jnp.float32(10.0), fp))
        K1_law = st.schedule(_f(a_f=1.0 - scale), K1g, K2g, 0.0)[0]  # the default law pressing with f*
        for m in (modes.SCANNING, modes.AVOIDING, modes.CONTACTING):
            K1, K2 = st.mode_stiffness(jnp.int32(m), pm, K1g, K2g, fp)
            np.testing.assert_allclose(K1, K1_law, rtol=1e-6)
        np.testing.assert_allclose(st.mode_stiffness(jnp.int32(modes.RECOVERY), pm, K1g, K2g, fp)[0], K1g)
    assert 0.5 < 1.0 - float(fa.a_f(jnp.float32(10.0), FP)) < 0.95, "a real softening at the default f_0"
    assert float(st.mode_stiffness(jnp.int32(modes.SCANNING), pm, K1g, K2g, FP)[1]) == 50.0
    assert float(st.mode_stiffness(jnp.int32(modes.CONTACTING), pm, K1g, K2g, FP)[1]) == 0.0, "contacting: null space free"
    f = _f(a_n=0.8)
    assert float(st.schedule(f, K1g, K2g, 0.0)[1]) == pytest.approx(10.0)
    assert float(st.schedule(f, K1g, K2g, 0.0, an_compliance=0.0)[1]) == pytest.approx(50.0)


def test_min_jerk_boundaries_and_so3():
    p0, p1 = jnp.array([0.0, 0.0, 0.3]), jnp.array([0.1, -0.2, 0.25])
    R0 = so3.exp(jnp.array([0.1, 0.2, -0.3]))
    axis = jnp.array([1.0, 2.0, 2.0]) / 3.0
    R1 = R0 @ so3.exp(0.8 * axis)
    T = 2.0
    at = lambda t: modes.min_jerk(p0, R0, p1, R1, jnp.float32(t), T)
    p, R, v, a = at(0.0)
    np.testing.assert_allclose(p, p0, atol=1e-7)
    np.testing.assert_allclose(R, R0, atol=1e-6)
    np.testing.assert_allclose(v, 0.0, atol=1e-7)
    np.testing.assert_allclose(a, 0.0, atol=1e-7)
    p, R, v, a = at(T)
    np.testing.assert_allclose(p, p1, atol=1e-6)
    np.testing.assert_allclose(R, R1, atol=1e-6)
    np.testing.assert_allclose(v, 0.0, atol=1e-6)
    np.testing.assert_allclose(a, 0.0, atol=1e-6)
    p, R, v, a = at(T / 2)
    np.testing.assert_allclose(p, (p0 + p1) / 2, atol=1e-6)
    np.testing.assert_allclose(so3.log(R0.T @ R), 0.4 * axis, atol=1e-5, err_msg="half the rotation, same axis")
    np.testing.assert_allclose(v[:3], (p1 - p0) * 1.875 / T, atol=1e-6)  # peak speed 15/8 Δ/T
    # v and a are the time derivatives of p and of the orientation (ω = (Ṙ Rᵀ)^∨)
    h = 1e-3
    (pa, Ra, va, _), (pb, Rb, vb, _) = at(0.7 - h), at(0.7 + h)
    _, Rm, vm, am = at(0.7)
    np.testing.assert_allclose((pb - pa) / (2 * h), vm[:3], rtol=1e-2, atol=1e-4)
    np.testing.assert_allclose(so3.log(Rb @ Ra.T) / (2 * h), vm[3:], rtol=1e-2, atol=1e-4)
    np.testing.assert_allclose((vb - va) / (2 * h), am, rtol=2e-2, atol=1e-3)


def test_recovery_lands_on_the_neck_at_the_approach_speed():
    """modes.approach: from 8 cm above the path point (depth 19 mm below the surface, 5 mm clearance), a min-jerk
    over T_A to the hover point, then a descent along the probe axis whose speed never exceeds v_app = 4 cm/s
    (1.875 h / v_app long); p, v and a are continuous (they are the derivatives of one another: central
    differences) and end at rest on the path point; a start already below the hover height (a probe in
    contact, pushed sideways) keeps its height and is not lifted; a short descent lasts at least
    DESCENT_MIN_S, so the acceleration fed forward stays small."""
    n = jnp.array([0.0, 0.0, 1.0])  # the outward normal: the probe axis points down (R1's z column is −n)
    R1 = jnp.diag(jnp.array([1.0, -1.0, -1.0]))
    p1, depth, clear, v_app, T_A = jnp.array([0.01, 0.0, 0.03]), 0.019, 0.005, 0.04, 1.0
    p0 = p1 + jnp.array([0.03, -0.02, 0.08])
    R0 = R1 @ so3.exp(jnp.array([0.0, 0.2, 0.1]))
    at = jax.jit(lambda t, start: modes.approach(start, R0, p1, R1, n, depth + clear, v_app, t, 2.0, 0.1))
    T = float(at(0.0, p0)[4])
    reach = float(np.linalg.norm(np.asarray(p0 - p1) - np.array([0.0, 0.0, depth + clear])))  # to the hover point
    T_A = 1.875 * reach / 0.1  # its min-jerk at the peak speed recovery_speed = 0.1 m/s
    assert T == pytest.approx(T_A + 1.875 * (depth + clear) / v_app, rel=1e-5)
    ts = np.arange(0.0, T + 0.2, 1e-3, dtype=np.float32)
    p, R, v, a, _, T_hover = jax.vmap(at, in_axes=(0, None))(ts, p0)
    assert float(T_hover[0]) == pytest.approx(T_A, rel=1e-5), "the descent begins after the first stretch"
    np.testing.assert_allclose(p[0], p0, atol=1e-6)
    np.testing.assert_allclose(p[-1], p1, atol=1e-6)
    np.testing.assert_allclose(v[-1], 0.0, atol=1e-6)
    np.testing.assert_allclose(R[-1], R1, atol=1e-5)
    h = (p - p1) @ np.asarray(n)
    near = h <= depth + clear
    assert near.sum() > 500 and float(np.max(np.abs(v[near, 2]))) <= v_app * 1.0001, "at most v_app near the neck"
    surface = int(np.argmax(h <= depth))
    assert 0.7 * v_app < -float(v[surface, 2]) < 0.85 * v_app, "it meets the surface at ≈ 0.8 v_app"
    np.testing.assert_allclose(np.gradient(np.asarray(p), 1e-3, axis=0), v[:, :3], atol=2e-4)
    np.testing.assert_allclose(np.gradient(np.asarray(v[:, :3]), 1e-3, axis=0), a[:, :3], atol=2e-3)
    assert float(np.max(np.abs(np.diff(a[:, :3], axis=0)))) < 0.01, "no step in the acceleration fed forward"
    low = p1 + jnp.array([0.02, 0.0, 0.009])  # in contact, 9 mm above the path point, 2 cm aside: not lifted
    pl_, _, vl, _, Tl, _ = at(0.3, low)
    assert float(pl_[2]) == pytest.approx(float(low[2]), abs=1e-6)
    T_low = 1.875 * max(0.02, 0.1 * float(np.linalg.norm(so3.log(R0.T @ R1)))) / 0.1
    assert float(Tl) == pytest.approx(T_low + 1.875 * 0.009 / v_app, rel=1e-4), "a short way takes a short time"
    _, _, _, _, Tshort, _ = at(0.0, p1 + jnp.array([0.0, 0.0, 0.001]))  # only the turn to R1, then 1 mm down
    T_turn = 1.875 * 0.1 * float(np.linalg.norm(so3.log(R0.T @ R1))) / 0.1
    assert float(Tshort) == pytest.approx(T_turn + modes.DESCENT_MIN_S, rel=1e-4), "a 1 mm descent takes DESCENT_MIN_S"


# a scan path 19 mm below the neck's surface and the landing recovery's parameters (no descent gate)
LANDING_PATH = modes.ScanPath(p=jnp.array([[-0.04, 0.0, 0.04], [0.04, 0.0, 0.04]]), R=jnp.diag(jnp.array([1.0, -1.0, -1.0])),
                              T=jnp.float32(8.0), known_at=jnp.float32(0.0), q1=jnp.float32(0.0), depth=jnp.float32(0.019))
LANDING_MP = modes.ModeParams(delta=jnp.float32(8e-4), T_rec=jnp.float32(1.0), q1_min=jnp.float32(-2.8),
                              q1_max=jnp.float32(2.8), handover_time=jnp.float32(0.1), or_grouped=jnp.float32(0.0),
                              x2d_return=jnp.float32(0.8), approach_speed=jnp.float32(0.04),
                              approach_clearance=jnp.float32(0.005), recovery_speed=jnp.float32(0.1),
                              replan_error=jnp.float32(0.02), descent_gate=jnp.float32(0.0))


def test_a_recovery_pushed_off_its_path_restarts_from_the_probe():
    """modes.advance with replan_error = 2 cm: a recovery whose TCP a push has carried 5 cm above its path starts
    again from the TCP's pose (its set-point blends there over the handover instead of holding the stored
    displacement); 1 cm off, it goes on; with replan_error = 0 (the previous controller) it never restarts."""
    path, mp = LANDING_PATH, LANDING_MP
    start = path.p[0] + jnp.array([0.0, 0.0, 0.06])
    kw = dict(R=path.R, q1=jnp.float32(0.0), patient_p=jnp.zeros(3), patient_R=jnp.eye(3), side=jnp.float32(1.0))
    step = jax.jit(lambda st, p, mp: modes.advance(st, _f(a_p=0.2), TH, mp, path, p=p, t=jnp.float32(1.0), dt=1e-3, **kw))
    st = modes.init_state(start, path.R, jnp.float32(0.0))
    for _ in range(300):  # recovery starts and follows its path; the TCP tracks it exactly
        st, des = step(st, st.last_p, mp)
    assert int(st.mode) == modes.RECOVERY
    on_path = des.p
    st_small, _ = step(st, on_path + jnp.array([0.0, 0.0, 0.01]), mp)
    assert float(st_small.rec_t) == pytest.approx(float(st.rec_t) + 1e-3), "1 cm off: the recovery goes on"
    pushed = on_path + jnp.array([0.0, 0.0, 0.05])
    st_re, des_re = step(st, pushed, mp)
    assert float(st_re.rec_t) == 0.0 and int(st_re.mode) == modes.RECOVERY, "5 cm off: it restarts"
    np.testing.assert_allclose(st_re.rec_p0, pushed, atol=1e-6)
    np.testing.assert_allclose(des_re.p, des.p, atol=1e-4, err_msg="the set-point does not jump at the restart")
    for _ in range(100):  # the TCP held where the push left it: the set-point blends over to it
        st_re, des_re = step(st_re, pushed, mp)
    np.testing.assert_allclose(des_re.p, pushed, atol=2e-3)
    st_old, _ = step(st, pushed, mp._replace(replan_error=jnp.float32(0.0)))
    assert float(st_old.rec_t) > 0.29, "the previous controller keeps the displaced recovery"


def test_a_recovery_begun_off_the_neck_rises_and_waits_until_the_probe_is_over_it():
    """modes.descent_gate: a recovery that begins with the probe off the neck (a_p = 0.2 < a_pt, as the camera sees
    a turned head's) 5 mm above the path point — below the hover height depth + clearance = 24 mm, where a probe
    that kept scanning after the neck left sinks — rises to the hover height, holds there while the camera sees
    the probe off the neck, and lands once it sees it over the neck (a_p = 0.9).  Without the gate it keeps the
    start's height and lands without waiting; with the gate, a recovery begun over the neck (a probe pushed
    sideways in contact) keeps its height too."""
    path, mp = LANDING_PATH, LANDING_MP._replace(descent_gate=jnp.float32(1.0))
    kw = dict(R=path.R, q1=jnp.float32(0.0), patient_p=jnp.zeros(3), patient_R=jnp.eye(3), side=jnp.float32(1.0))
    step = jax.jit(lambda st, f, mp: modes.advance(st, f, TH, mp, path, p=st.last_p, t=jnp.float32(1.0), dt=1e-3, **kw))
    hover = float(path.p[0, 2]) + 0.019 + 0.005

    def run(mp, a_p=lambda k: 0.2 if k < 1500 else 0.9, aside=0.0, cycles=3000):
        """The set-point's height (cycles,) and whether each cycle was a recovery, a_p(k) the camera's."""
        st = modes.init_state(path.p[0] + jnp.array([aside, 0.0, 0.005]), path.R, jnp.float32(0.0))
        z, rec = [], []
        for k in range(cycles):  # the TCP tracks the set-point exactly
            st, des = step(st, _f(a_p=a_p(k)), mp)
            z.append(float(des.p[2]))
            rec.append(int(st.mode) == modes.RECOVERY)
        return np.array(z), np.array(rec)

    z, rec = run(mp)
    assert rec[:1500].all(), "a recovery throughout the wait"
    assert z[:1500].max() == pytest.approx(hover, abs=2e-4) and z[1400] == pytest.approx(hover, abs=2e-4), \
        "off the neck: up to the hover height, and held there while the probe is not over the neck"
    assert z[-1] == pytest.approx(float(path.p[0, 2]), abs=2e-4), "over the neck: it lands on the path point"
    z_no, _ = run(mp._replace(descent_gate=jnp.float32(0.0)))
    assert z_no.max() < float(path.p[0, 2]) + 0.0051 and z_no[1400] == pytest.approx(float(path.p[0, 2]), abs=2e-4), \
        "without the gate: the start's height kept, landed without waiting"
    # begun over the neck 6 cm off the path (a probe pushed sideways in contact): its height kept, and a_p falling
    # later does not hold it; nor does a_p falling in the middle of a descent
    z_in, rec_in = run(mp, a_p=lambda k: 0.9 if k < 5 else 0.2, aside=0.06)
    assert rec_in[1] and z_in.max() < float(path.p[0, 2]) + 0.0051, "begun over the neck: its height kept"
    assert z_in[-1] == pytest.approx(float(path.p[0, 2]), abs=2e-4), "and it lands without waiting"
    descending = int(np.argmax(z[1500:] < hover - 0.005)) + 1500  # 5 mm into the descent
    z_mid, _ = run(mp, a_p=lambda k: 0.2 if k < 1500 or k > descending else 0.9)
    assert z_mid[-1] == pytest.approx(float(path.p[0, 2]), abs=2e-4), "a descent under way is not held"


def test_mode_step_desired_values():
    """Guiding follows the current pose, waiting holds, avoiding moves x2d and comes back, t_p advances."""
    path = modes.ScanPath(p=jnp.array([[-0.04, 0.0, 0.04], [0.04, 0.0, 0.04]]), R=jnp.diag(jnp.array([1.0, -1.0, -1.0])),
                          T=jnp.float32(8.0), known_at=jnp.float32(1.0), q1=jnp.float32(0.0),
                          depth=jnp.float32(0.0))
    mp = modes.ModeParams(delta=jnp.float32(1e-3), T_rec=jnp.float32(1.0), q1_min=jnp.float32(-2.8),
                          q1_max=jnp.float32(2.8), handover_time=jnp.float32(0.0), or_grouped=jnp.float32(0.0),
                          x2d_return=jnp.float32(1.0), **OLD_RECOVERY)  # the paper's switch
    p, R = jnp.array([0.5, -0.04, 0.25]), path.R
    neck_p, neck_R = jnp.zeros(3), jnp.eye(3)
    st = modes.init_state(p, R, jnp.float32(0.1))
    kw = dict(p=p, R=R, q1=jnp.float32(0.1), patient_p=neck_p, patient_R=neck_R, side=jnp.float32(1.0))
    step = jax.jit(lambda st, f, t, **kw: modes.advance(st, f, TH, mp, path, t=t, dt=1e-3, **kw))  # one compile
    st1, des = step(st, _f(a_p=1), jnp.float32(0.5), **kw)
    assert int(st1.mode) == modes.WAITING and float(des.q1) == pytest.approx(0.1)
    np.testing.assert_allclose(des.p, p)
    st2, des = step(st1, _f(a_h=0.9), jnp.float32(2.0), **{**kw, "p": p + 0.1})
    assert int(st2.mode) == modes.GUIDING
    np.testing.assert_allclose(des.p, p + 0.1)
    # on track at the path start: scanning, t_p advances
    on = dict(kw, p=path.p[0])
    st3, des = step(st2, _f(a_p=1), jnp.float32(2.0), **on)
    assert int(st3.mode) == modes.SCANNING and float(st3.t_p) == pytest.approx(1e-3)
    for _ in range(100):
        st3, des = step(st3, _f(a_p=1, a_b=1.0), jnp.float32(2.0), **on)
    assert int(st3.mode) == modes.AVOIDING
    assert float(des.q1) == pytest.approx(0.1, abs=1e-4), "x2d offset grows by a_b Δ per cycle"
    for _ in range(150):
        st3, des = step(st3, _f(a_p=1), jnp.float32(2.0), **on)
    assert int(st3.mode) == modes.SCANNING and float(st3.x2d_offset) == 0.0, "x2d came back"
    assert float(st3.t_p) == pytest.approx(0.251, abs=1e-5)
    # pushed off track and out of contact: recovery with a min-jerk starting at the current pose
    off = dict(kw, p=path.p[0] + jnp.array([0.0, 0.0, 0.2]))
    st4, des = step(st3, _f(a_p=0.2), jnp.float32(2.0), **off)
    assert int(st4.mode) == modes.RECOVERY
    np.testing.assert_allclose(des.p, off["p"], atol=1e-6)
    np.testing.assert_allclose(des.v, 0.0, atol=1e-6)


def test_handover_keeps_the_q1_set_point_and_the_feed_forward_continuous():
    """With a handover time: a recovery that let q1 drift 0.3 rad from the scan's q1 ends, and scanning resumes
    from where recovery's x2d was, returning at x2d_return (not in one handover); guiding entered at recovery's
    peak velocity fades recovery's fed-forward twist out over the handover instead of dropping it."""
    path = modes.ScanPath(p=jnp.array([[-0.04, 0.0, 0.04], [0.04, 0.0, 0.04]]), R=jnp.diag(jnp.array([1.0, -1.0, -1.0])),
                          T=jnp.float32(8.0), known_at=jnp.float32(0.0), q1=jnp.float32(0.0), depth=jnp.float32(0.0))
    mp = modes.ModeParams(delta=jnp.float32(8e-4), T_rec=jnp.float32(1.0), q1_min=jnp.float32(-2.8),
                          q1_max=jnp.float32(2.8), handover_time=jnp.float32(0.1), or_grouped=jnp.float32(0.0),
                          x2d_return=jnp.float32(0.8), **OLD_RECOVERY)
    q1 = jnp.float32(0.3)
    start = path.p[0] + jnp.array([0.0, 0.0, 0.05])
    step = jax.jit(modes.advance)
    kw = dict(R=path.R, q1=q1, patient_p=jnp.zeros(3), patient_R=jnp.eye(3), side=jnp.float32(1.0), t=jnp.float32(1.0), dt=1e-3)
    st = modes.init_state(start, path.R, q1)
    for _ in range(1100):  # a whole recovery (1 s) toward the path start, ending on track
        st, des = step(st, _f(a_p=1), TH, mp, path, p=start, **kw)
    assert int(st.mode) == modes.RECOVERY
    q1_d = []
    for _ in range(200):
        st, des = step(st, _f(a_p=1), TH, mp, path, p=path.p[0], **kw)
        q1_d.append(float(des.q1))
    assert int(st.mode) == modes.SCANNING
    steps = np.abs(np.diff([0.3] + q1_d))
    # the set-point returns at x2d_return (0.8 mrad per cycle), the handover's blend catching up with it at most
    # twice as fast; without the held offset it would move 0.3 rad in the 0.1 s handover (5.6 mrad per cycle)
    assert steps.max() < 2 * 0.8e-3
    assert q1_d[-1] == pytest.approx(0.3 - 0.2 * 0.8, abs=2e-3)
    # guiding entered halfway through a recovery
    st = modes.init_state(start, path.R, q1)
    for _ in range(600):
        st, des = step(st, _f(a_p=1), TH, mp, path, p=start, **kw)
    v_rec = float(jnp.linalg.norm(des.v))
    assert int(st.mode) == modes.RECOVERY and v_rec > 0.05
    vs = []
    for _ in range(150):
        st, des = step(st, _f(a_h=0.9), TH, mp, path, p=start, **kw)
        vs.append(float(jnp.linalg.norm(des.v)))
    assert int(st.mode) == modes.GUIDING
    assert vs[0] == pytest.approx(v_rec, rel=1e-3) and vs[-1] == 0.0, "the twist fades out over the handover"
    assert np.abs(np.diff([v_rec] + vs)).max() < 0.05 * v_rec, "no step"


def _point_mass(tp, K_of_k, pd_of_k, steps=1000, dt=1e-3, ff=0.0, x0=0.05):
    """A 1 kg point mass on the tank-scheduled spring K (N/m, all three axes) toward a set-point p_d (3,), with
    damping D = 2√10 and a feed-forward force ff [N] along x gated by the tank; semi-implicit Euler
    as MuJoCo's.  Returns the controller-port measure max_t [V_c − V_c(0) + Σ Δxᵀ F], the tank energy (steps,)
    and the applied K (steps,)."""
    from hicjax.core.signals import Desired

    D, R = 2.0 * jnp.sqrt(10.0), jnp.eye(3)

    def step(c, k):
        x, v, ts, W = c
        des = Desired(p=pd_of_k(k), R=R, v=jnp.zeros(6), a=jnp.zeros(6), q1=jnp.float32(0.0))
        K = K_of_k(k)
        ts, des, e = tank.apply_targets(ts, tp, jnp.full(6, K).at[3:].set(0.0), jnp.float32(0.0), des, x, R,
                                   jnp.float32(0.0))
        F_ff = jnp.zeros(3).at[0].set(ff)
        F_rest = -ts.K1[:3] * e[:3] - D * v
        g = tank.inject_gate(ts, tp, dt * ((v + dt * F_rest) @ F_ff + dt * F_ff @ F_ff))  # tank.injection_bound, M = 1
        Vc = tank.spring_energy(ts.K1, e, ts.K2, jnp.float32(0.0)) + tp.enabled * ts.energy
        F = -ts.K1[:3] * e[:3] - D * v + g * F_ff
        v_new = v + dt * F
        x_new = x + dt * v_new
        dx = x_new - x
        E = ts.energy
        ts, _ = tank.book(ts, tp, dx @ (g * F_ff), dx @ (D * v))
        return (x_new, v_new, ts, W + dx @ F), (Vc, W, E, ts.K1[0])

    x0 = jnp.array([x0, 0.0, 0.0])
    ts0 = tank.initial_state(tp, jnp.full(6, K_of_k(0)).at[3:].set(0.0), jnp.float32(0.0), jnp.zeros(3), R, jnp.float32(0.0))
    _, (Vc, W, E, K) = jax.lax.scan(step, (x0, jnp.zeros(3), ts0, jnp.float32(0.0)), jnp.arange(steps))
    return jnp.max(Vc - Vc[0] + W), E, K


def _tank(enabled, T0=0.05):
    return tank.TankParams(enabled=jnp.float32(enabled), T0=jnp.float32(T0), T_max=jnp.float32(10.0),
                           T_min=jnp.float32(0.01), sigma=jnp.float32(0.5), band=jnp.float32(0.02),
                           rise=jnp.float32(0.1))


def test_the_tank_books_the_dampings_injected_work_in_full():
    """After a step, the damping's work W: a fraction σ refills the tank when it dissipates (W > 0), and all of it
    is paid when it injects (W < 0: the filtered velocity lags a reversal and the damping force pushes the arm);
    the sums stay exact over many small bookings (compensated)."""
    tp = _tank(1.0, T0=5.0)
    ts = tank.initial_state(tp, jnp.zeros(6), jnp.float32(0.0), jnp.zeros(3), jnp.eye(3), jnp.float32(0.0))
    assert float(tank.book(ts, tp, jnp.float32(0.0), jnp.float32(0.2))[0].energy) == pytest.approx(5.0 + 0.5 * 0.2)
    assert float(tank.book(ts, tp, jnp.float32(0.0), jnp.float32(-0.2))[0].energy) == pytest.approx(5.0 - 0.2)
    step = jax.jit(lambda s, _: (tank.book(s, tp, jnp.float32(1e-7), jnp.float32(0.0))[0], None))
    after, _ = jax.lax.scan(step, ts, None, length=100_000)
    assert float(after.energy) + float(after.energy_c) == pytest.approx(5.0 - 0.01, abs=1e-7), "100,000 × 0.1 µJ"


def test_tank_pays_for_a_stiffness_jump_and_throttles_it():
    """K jumps 10 → 1000 N/m at 0.2 s, where x has decayed to ≈ 4.3 cm: the jump injects ½ ΔK x̃² ≈ 0.9 J."""
    K_of_k = lambda k: jnp.where(k < 200, 10.0, 1000.0)
    pd = lambda k: jnp.zeros(3)
    measure_off, _, K_off = _point_mass(_tank(0.0), K_of_k, pd)
    measure_on, E_on, K_on = _point_mass(_tank(1.0), K_of_k, pd)
    assert float(measure_off) > 0.8, float(measure_off)
    assert float(measure_on) < 1e-3, "with the tank on the controller stays passive"
    assert float(E_on.min()) >= 0.01 - 1e-6, "the tank never goes below its floor"
    assert float(K_on[250]) < 0.5 * float(K_off[250]), "the stiffness rise was throttled"


def test_tank_pays_for_a_set_point_jump():
    """The set-point jumps 10 cm at 0.2 s on a 500 N/m spring, the mass at rest on it (2.5 J): a full tank (9 J) pays it
    and the law is
    unchanged; a nearly empty one (0.05 J) lets the set-point follow only as its energy allows; without the
    tank the jump shows in the measure."""
    K_of_k = lambda k: jnp.float32(500.0)
    pd = lambda k: jnp.where(k < 200, jnp.zeros(3), jnp.array([0.1, 0.0, 0.0]))
    measure_off, E_off, _ = _point_mass(_tank(0.0), K_of_k, pd, x0=0.0)
    measure_full, E_full, _ = _point_mass(_tank(1.0, T0=9.0), K_of_k, pd, x0=0.0)
    measure_low, E_low, _ = _point_mass(_tank(1.0), K_of_k, pd, x0=0.0)
    assert float(measure_off) > 2.0, float(measure_off)
    assert float(measure_full) < 1e-3 and float(measure_low) < 1e-3
    assert float(E_full[199] - E_full[200]) == pytest.approx(0.5 * 500 * 0.1**2, rel=1e-4), \
        "the full tank pays ½K((x − p_d,new)² − (x − p_d,old)²) at x = 0"
    assert float(E_low.min()) >= 0.01 - 1e-6
    np.testing.assert_allclose(E_off - 0.05, E_full - 9.0, atol=1e-5, err_msg="a full tank keeps the disabled one's books")


def test_tank_gate_and_feed_forward_injection():
    """φ(r) ≤ r, φ = 1 from r = 2, continuous; a 20 N feed-forward force on a moving mass drains a 0.05 J tank to
    its floor, not below, and is then scaled down; with ample energy the force acts in full."""
    r = jnp.linspace(0.0, 4.0, 401)
    g = tank.gate(r, jnp.ones_like(r), jnp.float32(1.0))
    assert bool(jnp.all(g <= r + 1e-7)) and bool(jnp.all(g[r >= 2.0] == 1.0)) and float(g[0]) == 0.0
    assert float(jnp.max(jnp.abs(jnp.diff(g)))) < 0.02, "continuous"
    assert bool(jnp.all(jnp.diff(g) >= 0)), "monotone in the available energy"
    g_band = tank.gate(r, jnp.full_like(r, 1e-3), jnp.float32(1.0))  # a small demand: only the band's fade acts
    np.testing.assert_allclose(g_band, jnp.where(r < 1, 3 * r**2 - 2 * r**3, 1.0), atol=1e-6)
    assert float(tank.gate(jnp.float32(2.0), jnp.float32(-1.0), jnp.float32(1.0))) == 1.0, "returns are accepted"
    demand = jnp.linspace(-1e-3, 1e-3, 201)  # a low tank (u = 0.2) whose demand changes sign
    g_sign = tank.gate(jnp.full_like(demand, 0.2), demand, jnp.float32(1.0))
    np.testing.assert_allclose(g_sign, 3 * 0.2**2 - 2 * 0.2**3, rtol=1e-6, err_msg="continuous in the demand")
    pd = lambda k: jnp.array([0.3, 0.0, 0.0])  # a far set-point keeps the mass moving along +x
    measure_low, E_low, _ = _point_mass(_tank(1.0), lambda k: jnp.float32(50.0), pd, ff=20.0)
    measure_off, _, _ = _point_mass(_tank(0.0), lambda k: jnp.float32(50.0), pd, ff=20.0)
    assert float(measure_low) < 1e-3 and float(E_low.min()) >= 0.01 - 1e-6
    assert float(measure_off) > 1.0, float(measure_off)


def test_rate_limiter_against_a_hand_computed_sequence():
    """libfranka's limitRate: each cycle the user command (the law's torque without gravity, as a Franka user
    sends it) moves at most τ̇_max dt toward the new one; the robot adds gravity; then the torque limits.  τ̇_max =
    1000 N m/s, dt = 1 ms: at most 1 N m per cycle.  On joint 1 the gravity torque changes by 3 N m per cycle (a
    fast motion) under a constant user command: nothing is limited and its rate is 0, where a check on the
    torque with gravity would read 3,000 N m/s and stop."""
    from hicjax.control import robot

    tau_max = jnp.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
    raw = [0.0, 0.5, 3.0, 3.0, -1.0, 13.5]  # on joint 5 (limit 12 N m), no gravity there
    sent_expected = [0.0, 0.5, 1.5, 2.5, 1.5, 2.5]
    rate_expected = [0.0, 500.0, 2500.0, 0.0, 4000.0, 14500.0]
    on = robot.RobotParams(rate_limit=jnp.float32(1.0), tau_rate_max=jnp.float32(1000.0), dq_max=jnp.ones(7),
                           reflex_tau=jnp.ones(7), reflex_force=jnp.float32(20.0))
    off = on._replace(rate_limit=jnp.float32(0.0))
    g0 = jnp.zeros(7).at[0].set(20.0)
    st_on = st_off = robot.RobotState(tau=g0 + jnp.zeros(7).at[0].set(5.0), tau_d=jnp.zeros(7).at[0].set(5.0),
                                      tau_d_raw=jnp.zeros(7).at[0].set(5.0), misses=jnp.int32(0))
    for k, (r, s_exp, rate_exp) in enumerate(zip(raw, sent_expected, rate_expected)):
        g = g0.at[0].add(3.0 * (k + 1))
        cmd = g + jnp.zeros(7).at[4].set(r).at[0].set(5.0)
        st_on, sent = robot.limit(st_on, cmd, g, on, tau_max, 1e-3)
        assert float(sent.tau[4]) == pytest.approx(s_exp, abs=1e-5)
        assert float(sent.raw_rate[4]) == pytest.approx(rate_exp, rel=1e-5, abs=1e-3)
        assert float(sent.tau[0]) == pytest.approx(float(cmd[0]), abs=1e-5) and float(sent.raw_rate[0]) == 0.0
        st_off, sent_off = robot.limit(st_off, cmd, g, off, tau_max, 1e-3)
        assert float(sent_off.tau[4]) == pytest.approx(min(r, 12.0), abs=1e-6), "off: the command, saturated"
    assert float(sent_off.saturation) == pytest.approx(1.5, abs=1e-5)


def test_tank_gate_has_finite_derivatives_at_vanishing_demands():
    """γ(available, demand, band) and its derivative in the demand at demands of 1e-30 … 1e-6 J, 0 and below 0:
    finite (the untaken branch of the where no longer divides by the tiny demand); the value is 1 for a demand
    the tank covers twice, and falls as the demand exceeds half of what is available."""
    g = jax.jit(jax.value_and_grad(lambda d: tank.gate(jnp.float32(0.5), d, jnp.float32(0.2))))
    for d in (1e-30, 1e-20, 1e-10, 1e-6, 0.0, -1e-20, -1.0):
        v, dv = g(jnp.float32(d))
        assert float(v) == 1.0 and float(dv) == 0.0, d
    v_hi, dv_hi = g(jnp.float32(1.0))  # r = 0.5: φ = r − r²/4
    assert float(v_hi) == pytest.approx(0.5 - 0.25 * 0.25, rel=1e-6) and float(dv_hi) < 0.0


def test_a_thresholds_pathwise_derivative_is_exactly_zero():
    """Algorithm 1's thresholds enter only comparisons: at a state where a_f is near a_ft (the task test decides
    between scanning and recovery there) the derivative of the desired values in a_ft is exactly 0, while the
    desired pose itself jumps (recovery's set-point, not the scan's) when a_ft crosses a_f — the discontinuity
    that only a zeroth-order estimate sees (tunespec.SWITCH_ONLY, engines.batch_estimator)."""
    path = modes.ScanPath(p=jnp.array([[-0.04, 0.0, 0.04], [0.04, 0.0, 0.04]]), R=jnp.diag(jnp.array([1.0, -1.0, -1.0])),
                          T=jnp.float32(8.0), known_at=jnp.float32(0.1), q1=jnp.float32(0.0), depth=jnp.float32(0.0))
    mp = modes.ModeParams(delta=jnp.float32(1e-3), T_rec=jnp.float32(0.2), q1_min=jnp.float32(-2.8),
                          q1_max=jnp.float32(2.8), handover_time=jnp.float32(0.0), or_grouped=jnp.float32(0.0),
                          x2d_return=jnp.float32(1.0), **OLD_RECOVERY)
    th = fa.Thresholds(*(jnp.float32(x) for x in TH))
    st0 = modes.init_state(path.p[0], path.R, jnp.float32(0.1))._replace(mode=jnp.int32(modes.SCANNING))
    far = path.p[0] + jnp.array([0.0, 0.0, 0.05])  # off track: only a_f > a_ft keeps the task modes

    def des(a_ft):
        _, d = modes.advance(st0, _f(a_p=1, a_f=0.52), th._replace(a_ft=a_ft), mp, path, p=far, R=path.R,
                             q1=jnp.float32(0.1), patient_p=jnp.zeros(3), patient_R=jnp.eye(3), t=jnp.float32(1.0),
                             side=jnp.float32(1.0), dt=1e-3)
        return d.p

    d_des = jax.jit(jax.vmap(jax.jacfwd(des)))  # compiled once for the five thresholds
    np.testing.assert_array_equal(d_des(jnp.array([0.3, 0.5, 0.51, 0.53, 0.7], jnp.float32)), np.zeros((5, 3)))
    values = jax.jit(jax.vmap(des))(jnp.array([0.51, 0.53], jnp.float32))
    jump = float(jnp.linalg.norm(values[1] - values[0]))
    assert jump > 0.04, "recovery starts at the current pose, 5 cm from the scan's set-point"
