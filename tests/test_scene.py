"""The scene against native MuJoCo, its published parameters, the neck calibration and type stability."""

import copy

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

import hicjax
from hicjax.sim import dynamics
from hicjax.sim.scene import mjx
from tests.conftest import random_arm_states

# float32 MJX vs float64 native MuJoCo: positions to 1e-5 m, inertia / forces to 1e-4 relative.
ATOL_POS, RTOL = 1e-5, 1e-4


@pytest.fixture(scope="module")
def forward(scene):
    return jax.jit(lambda d: mjx.forward(scene.mx, d))


def native(scene, q, qd):
    d = mujoco.MjData(scene.mj)
    d.qpos[:7], d.qvel[:7] = q, qd
    mujoco.mj_forward(scene.mj, d)
    return d


def test_mjx_matches_native_at_random_states(scene, forward):
    q, qd = random_arm_states(scene, 5)
    for qi, qdi in zip(q, qd):
        dn = native(scene, qi, qdi)
        dx = forward(hicjax.init_data(scene, qi, qdi))
        tcp = scene.ids.tcp_site
        np.testing.assert_allclose(dx.site_xpos[tcp], dn.site_xpos[tcp], atol=ATOL_POS)
        np.testing.assert_allclose(dx.site_xmat[tcp].ravel(), dn.site_xmat[tcp], atol=1e-5)
        Mn = np.zeros((scene.mj.nv, scene.mj.nv))
        mujoco.mj_fullM(scene.mj, dn, Mn)
        np.testing.assert_allclose(mjx.full_m(scene.mx, dx), Mn, rtol=RTOL, atol=1e-5)
        np.testing.assert_allclose(dx.qfrc_bias, dn.qfrc_bias, rtol=RTOL, atol=1e-4)


@pytest.fixture(scope="module")
def roll(scene):
    """f(d, s) -> qpos of 1000 mjx.steps under τ = s g(q): s = 0 free motion, s = 1 gravity compensation."""

    def step(c, _):
        d, s = c
        d = mjx.step(scene.mx, d.replace(ctrl=s * dynamics.gravity(scene, d.qpos[:7])))
        return (d, s), d.qpos

    return jax.jit(lambda d, s: jax.lax.scan(step, (d, jnp.float32(s)), None, length=1000)[1])


def test_free_motion_rollout_matches_native(scene, roll):
    """200 steps with zero torque from a moving state: the arm falls and swings under gravity."""
    q, qd = random_arm_states(scene, 1, seed=3)
    steps = 200
    qpos = roll(hicjax.init_data(scene, q[0], qd[0]), 0.0)[:steps]
    dn = native(scene, q[0], qd[0])
    qn = []
    for _ in range(steps):
        mujoco.mj_step(scene.mj, dn)
        qn.append(dn.qpos.copy())
    qn = np.array(qn)
    moved = np.abs(qn[-1, :7] - q[0]).max()
    assert moved > 0.05, "the free motion should move the arm"
    # float32 integration of a chaotic-ish pendulum over 0.2 s: agree to 1e-3 rad
    np.testing.assert_allclose(qpos[:, :7], qn[:, :7], atol=1e-3)


def test_gravity_compensation_holds_the_arm(scene, roll):
    """τ = g(q) at every step: the TCP drifts < 1 mm over 1 s."""
    d0 = hicjax.init_data(scene)
    qN = roll(d0, 1.0)[-1]
    p0 = dynamics.kinematics(scene, d0.qpos[:7]).p
    pN = dynamics.kinematics(scene, qN[:7]).p
    assert float(jnp.linalg.norm(pN - p0)) < 1e-3


def _native_tissue(scene, d, neck_v, scale=1.0):
    """Native MuJoCo's own reading of the probe–neck contact (hicjax/sim/tissue.py's law on MuJoCo's geometry):
    mj_geomDistance's signed distance and closest points of the two capsules, the probe's velocity at the contact
    point from mj_jac, the neck moving at neck_v (3,) [m/s] (world).  Returns (depth [m], normal (3,), point (3,),
    the probe's force on the neck (3,) [N])."""
    from hicjax.sim import tissue

    m, ids = scene.mj, scene.ids
    fromto = np.zeros(6)
    dist = mujoco.mj_geomDistance(m, d, ids.probe_tip_geom, ids.neck_geom, 0.5, fromto)
    a, b = fromto[:3], fromto[3:]
    n = np.sign(dist) * (b - a) / np.linalg.norm(b - a)  # probe → neck (b − a points back into the probe when deep)
    point = 0.5 * (a + b)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, None, point, ids.probe_body)
    v = jacp @ d.qvel - np.asarray(neck_v)
    k, c = tissue.NECK_K * scale, 10.0 * np.sqrt(scale)  # scenario.neck_damping's default × √k
    rate = v @ n
    f_n = max(k * -dist + c * rate, 0.0) if dist < 0 else 0.0
    v_t = v - rate * n
    return -dist, n, point, f_n * n + tissue.NECK_MU * f_n * v_t / np.sqrt(v_t @ v_t + tissue.SLIP_V ** 2)


def _apply(scene, d, f, point):
    """The probe's force on the neck f (3,) [N] at ``point`` applied to native MuJoCo's data as physics.advance
    applies it: its reaction on the probe at its centre of mass, the force itself on the (mocap) neck."""
    ids = scene.ids
    d.xfrc_applied[ids.probe_body] = np.r_[-f, np.cross(point - d.xipos[ids.probe_body], -f)]
    d.xfrc_applied[ids.neck_body] = np.r_[f, 0.0, 0.0, 0.0]


def _pressed(scene, force_n, steps, scale=1.0, neck_v=(0.0, 0.0, 0.0), move_from=0):
    """Native MuJoCo with the tissue's force (``_native_tissue``): hold the probe vertical over the neck and push
    down with force_n [N] at the TCP for ``steps``, the neck moving at neck_v (world) [m/s] from step move_from.
    Returns (the MjData, the force on the neck at each step (steps, 3))."""
    m, ids = scene.mj, scene.ids
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    tcp = scene.ids.tcp_site
    neck0 = d.mocap_pos[ids.neck_mocap].copy()
    xy_target = np.array([0.5, 0.0])  # above the neck axis
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    d_static = mujoco.MjData(m)  # same q, zero velocity: qfrc_bias = g(q)
    forces = []
    for i in range(steps):
        moving = i >= move_from
        d.mocap_pos[ids.neck_mocap] = neck0 + max(i - move_from, 0) * m.opt.timestep * np.asarray(neck_v)
        mujoco.mj_forward(m, d)
        d_static.qpos[:] = d.qpos
        mujoco.mj_forward(m, d_static)
        g = d_static.qfrc_bias[:7]
        mujoco.mj_jacSite(m, d, jp, jr, tcp)
        Jp, Jr = jp[:, :7], jr[:, :7]
        R = d.site_xmat[tcp].reshape(3, 3)
        e_xy = np.r_[d.site_xpos[tcp][:2] - xy_target, 0.0]
        v = Jp @ d.qvel[:7]
        w_err = 0.5 * (np.cross(R[:, 0], [1, 0, 0]) + np.cross(R[:, 1], [0, -1, 0]) + np.cross(R[:, 2], [0, 0, -1]))
        F = np.array([0.0, 0.0, -force_n]) - 2000 * e_xy - 80 * v * np.array([1, 1, 0]) - np.array([0, 0, 20 * v[2]])
        d.ctrl[:] = g + Jp.T @ F + Jr.T @ (100 * w_err - 5 * Jr @ d.qvel[:7]) - 5 * d.qvel[:7]
        _, _, point, f = _native_tissue(scene, d, np.asarray(neck_v) * moving, scale)
        _apply(scene, d, f, point)
        forces.append(f)
        mujoco.mj_step(m, d)
    return d, np.array(forces)


def test_neck_calibration(scene):
    """A quasi-static 10 N push of the probe into the neck indents it 5-15 mm (10 mm: the tissue is the contact).
    The tissue's law on native MuJoCo's geometry and step (``_native_tissue``, float64): that hicjax's pipeline
    computes the same force is the next test's."""
    d, f = _pressed(scene, 10.0, 3000)
    mujoco.mj_forward(scene.mj, d)
    depth = _native_tissue(scene, d, np.zeros(3))[0]
    assert abs(np.linalg.norm(f[-1]) - 10.0) < 0.1
    assert 0.005 <= depth <= 0.015 and depth == pytest.approx(0.010, abs=2e-4), f"{depth * 1e3:.2f} mm at 10 N"


def test_the_tissue_contact_and_its_step_match_native_mujoco(scene):
    """The probe pressed on the neck at 12 N, then the neck moving under it as in a head turn (sideways at 0.1 and
    0.3 m/s), a sneeze (into the probe at 0.15 m/s), both, and along its axis (0.1 m/s, sliding): hicjax's contact
    (physics.probe_neck: the capsules' depth, normal and point from its own closest-point solution, the probe's
    velocity from its own Jacobian) gives the force native MuJoCo's geometry gives (mj_geomDistance, mj_jac) to
    1 mN, the friction on its cone (μ f_n) when sliding; and MJX's step with that force applied the accelerations
    of native MuJoCo's to 0.01 rad/s².  The neck turned 4 cm sideways meets the probe's flank: the same."""
    from types import SimpleNamespace

    from hicjax.sim import humans, physics, scenario, sensing, tissue

    m, ids = scene.mj, scene.ids
    geo = scenario.geometry(scene)
    d, _ = _pressed(scene, 12.0, 3000)
    step = jax.jit(lambda dx, kin, qd, hum: physics.advance(scene, geo, physics.SimModel(scene.mx, tissue.tissue(
        jnp.float32(1.0), jnp.float32(10.0))), dx, dx.ctrl, hum, kin, qd)[0])
    R_n = np.asarray(geo.patient_R)
    cases = [([0.0, 0.0, 0.0], False), ([0.0, 0.1, 0.0], False), ([0.0, 0.3, 0.0], False), ([0.0, 0.0, 0.15], False),
             ([0.0, 0.2, 0.15], False), ([0.1, 0.0, 0.0], False), ([0.0, -0.1, 0.0], True)]
    for v_n, flank in cases:  # v_n: the neck's velocity in the neck frame [m/s]; flank: the turned neck
        dn = copy.deepcopy(d)
        if flank:  # the neck's side against the middle of the probe's tip, 6 mm deep: axes r + r_tip − 6 mm apart
            mujoco.mj_forward(m, dn)
            dn.mocap_pos[ids.neck_mocap] = dn.geom_xpos[ids.probe_tip_geom] + (
                geo.neck_radius + geo.tip_radius - 0.006) * R_n[:, 1]
        mujoco.mj_forward(m, dn)
        depth, n, point, f_ref = _native_tissue(scene, dn, R_n @ v_n)
        assert depth > 0.003 and np.linalg.norm(f_ref) > 5.0, (v_n, flank)
        if flank:
            assert abs(n @ R_n[:, 1]) > 0.9, "the flank: the normal across the neck's axis"
        kin = dynamics.kinematics(scene, jnp.asarray(dn.qpos[:7], jnp.float32))
        qd = jnp.asarray(dn.qvel[:7], jnp.float32)
        hum = SimpleNamespace(neck_origin=jnp.asarray(dn.mocap_pos[ids.neck_mocap], jnp.float32),
                              neck_v=jnp.asarray(v_n, jnp.float32))
        ct, f = physics.probe_neck(geo, kin, qd, hum, tissue.tissue(jnp.float32(1.0), jnp.float32(10.0)))
        assert float(ct.depth) == pytest.approx(depth, abs=2e-6)
        np.testing.assert_allclose(np.asarray(ct.point), point, atol=2e-6)
        np.testing.assert_allclose(np.asarray(f), f_ref, atol=1e-3, err_msg=str((v_n, flank)))
        if v_n[0]:  # sliding along the axis at 0.1 m/s ≫ SLIP_V: the friction on the cone
            f_n = f_ref @ n
            assert np.linalg.norm(f_ref - f_n * n) == pytest.approx(tissue.NECK_MU * f_n, rel=0.01)
        # one step: MJX through physics.advance against native MuJoCo with the same force applied at the same point
        full = humans.parked(geo, kin)._replace(neck_origin=hum.neck_origin, neck_v=hum.neck_v)
        ref = copy.deepcopy(dn)
        _apply(scene, ref, f_ref, point)
        ref.mocap_pos[ids.patient_mocap] = geo.patient_p
        mujoco.mj_step(m, ref)
        start = mjx.put_data(m, dn)
        ours = step(jax.tree_util.tree_map(lambda x, t: jnp.asarray(x, t.dtype), start, hicjax.init_data(scene)),
                    kin, qd, full)
        np.testing.assert_allclose(np.asarray(ours.qacc)[:7], ref.qacc[:7], atol=1e-2, err_msg=str((v_n, flank)))
        # what the next cycle reads: the force on the neck, and the joint torque of the probe's wrench (tau_e_true)
        np.testing.assert_allclose(np.asarray(sensing.neck_contact(scene, ours)), f_ref, atol=1e-3)
        w = np.asarray(ours.xfrc_applied[ids.probe_body], np.float64)
        qfrc = np.zeros(m.nv)
        mujoco.mj_applyFT(m, dn, w[:3].copy(), w[3:].copy(), dn.xipos[ids.probe_body].copy(), ids.probe_body, qfrc)
        np.testing.assert_allclose(np.asarray(sensing.probe_torque(kin, geo, jnp.asarray(w, jnp.float32))), qfrc[:7],
                                   atol=2e-3)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jac(m, dn, jacp, None, point, ids.probe_body)
        np.testing.assert_allclose(qfrc[:7], -jacp[:, :7].T @ f_ref, atol=2e-3, err_msg="the reaction at the point")


def test_the_stiffest_neck_presses_and_slides_without_chatter(scene):
    """The tissue's law, explicit in time (the force of a step's start state), is stable at 1 ms on the stiffest
    fibrotic neck (8.4 × nominal), on native MuJoCo (``_native_tissue``; hicjax applies the same force: the test
    before) while the neck
    slides 2 cm under the pressed probe at 5 cm/s (a head turn's pace) and rises 8 mm into it at 2 cm/s: never off
    the neck, no one-cycle step of the force above 0.5 N (the pyramidal contact's drop-outs were 12 N steps)."""
    _, f = _pressed(scene, 10.0, 2400, scale=8.4, neck_v=(-0.05, 0.0, 0.02), move_from=2000)
    for forces in (f[1000:2000], f[2000:]):
        mag = np.linalg.norm(forces, axis=1)
        assert mag.min() > 5.0
        assert np.abs(np.diff(mag)).max() < 0.5


def test_the_neck_moves_with_the_patient_in_mjx_as_in_native_mujoco(scene, forward):
    """The neck is a mocap body of its own (MJX moves a mocap body but not the bodies below it, native MuJoCo does):
    moved 15 mm up and 10 mm sideways in the neck frame, its geometry moves the same in MJX and native MuJoCo."""

    m, ids = scene.mj, scene.ids
    offset = np.array([0.0, 0.010, 0.015])  # neck frame
    d = mujoco.MjData(m)
    rest = mujoco.MjData(m)
    mujoco.mj_forward(m, rest)
    R = rest.xmat[ids.patient_body].reshape(3, 3)
    d.mocap_pos[ids.neck_mocap] += R @ offset
    mujoco.mj_forward(m, d)
    d0 = hicjax.init_data(scene)  # the arm at home: it does not move the neck
    dx = forward(d0.replace(mocap_pos=d0.mocap_pos.at[ids.neck_mocap].add(jnp.asarray(R @ offset, jnp.float32))))
    moved = d.geom_xpos[ids.neck_geom] - rest.geom_xpos[ids.neck_geom]
    np.testing.assert_allclose(moved, R @ offset, atol=1e-9)
    np.testing.assert_allclose(np.asarray(dx.geom_xpos[ids.neck_geom]), d.geom_xpos[ids.neck_geom], atol=1e-6)
    # MJX and a mocap body's children: the body moves, a child would not (the head geom is the mocap's own)
    lifted = forward(d0.replace(mocap_pos=d0.mocap_pos.at[ids.patient_mocap, 2].add(0.015)))
    assert float(lifted.xpos[ids.patient_body][2] - rest.xpos[ids.patient_body][2]) == pytest.approx(0.015, abs=1e-6)


def test_published_limits_and_masses(scene):
    m = scene.mj
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 0], [-87, -87, -87, -87, -12, -12, -12])
    assert all(m.actuator_gainprm[:, 0] == 1) and all(m.actuator_biastype == 0), "plain torque motors"
    q_max = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
    q_min = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
    np.testing.assert_allclose(m.jnt_range[:7], np.c_[q_min, q_max])
    # Gaz et al. 2019: links 1-7 weigh 16.062132 kg together
    assert abs(sum(m.body_mass[b] for b in scene.ids.link_bodies) - 16.062132) < 1e-6
    assert m.opt.timestep == 0.001


def test_init_data_is_type_stable(scene):
    """init_data's types are mjx.step's output types, leaf by leaf (pytree, shape, dtype, weak type: what a jitted
    step's cache is keyed on), so a jitted step fed init_data and then its own output compiles once.  Checked on
    the step's abstract evaluation: nothing is compiled."""
    d0 = hicjax.init_data(scene)
    d1 = jax.eval_shape(lambda d: mjx.step(scene.mx, d), d0)
    assert jax.tree_util.tree_structure(d0) == jax.tree_util.tree_structure(d1)
    typ = lambda x: (x.shape, jnp.dtype(x.dtype), bool(x.weak_type))
    changed = [(jax.tree_util.keystr(path), typ(jax.typeof(a)), typ(b))
               for (path, a), b in zip(jax.tree_util.tree_leaves_with_path(d0), jax.tree_util.tree_leaves(d1))
               if typ(jax.typeof(a)) != typ(b)]
    assert not changed, f"init_data's leaves differ from a step's output: {changed}"


def test_scene_cli(capsys):
    from hicjax.cli import main

    assert main(["scene"]) == 0
    out = capsys.readouterr().out
    assert "87, 87, 87, 87, 12, 12, 12" in out and "neck tissue (the probe–neck contact): 1000 N/m" in out
    assert main(["scene", "--scene", "/does/not/exist.xml"]) == 2
    assert "could not load the scene" in capsys.readouterr().err


def test_a_scene_with_a_mujoco_contact_or_a_jointed_neck_is_refused(tmp_path):
    """hicjax's scene has no MuJoCo contact (the tissue and the hands are forces it computes): a scene file with one,
    with the neck on joints as before 2026-12-25, or with the neck away from the patient, is refused with what to
    do."""
    from hicjax.sim.scene import scene_path

    xml = open(scene_path()).read()
    paired = tmp_path / "paired.xml"
    paired.write_text(xml.replace("<actuator>", '<contact><pair geom1="probe_tip" geom2="neck"/></contact>\n  <actuator>'))
    with pytest.raises(ValueError, match="has MuJoCo contacts"):
        hicjax.load_scene(str(paired))
    jointed = tmp_path / "jointed.xml"
    jointed.write_text(xml.replace('<body name="neck" mocap="true"', '<body name="neck"').replace(
        '<geom name="neck" ', '<joint name="neck_z" type="slide" axis="0 0 1"/><geom name="neck" '))
    with pytest.raises(ValueError, match="must be a mocap body"):
        hicjax.load_scene(str(jointed))
    from hicjax.sim import scenario

    offset = tmp_path / "offset.xml"
    offset.write_text(xml.replace('<body name="neck" mocap="true" pos="0.5 0 0.20"', '<body name="neck" mocap="true" pos="0.5 0 0.25"'))
    with pytest.raises(ValueError, match="the patient's pose"):
        scenario.geometry(hicjax.load_scene(str(offset)))


def test_import_is_quiet():
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", "import hicjax"], capture_output=True, text=True, check=True)
    assert "warp" not in (out.stdout + out.stderr).lower()


def test_mjx_line_search_patch_is_still_needed(scene):
    """scene.patch_mjx_line_search floors the line search's curvature: without it, the gradient of one MJX step
    of the arm at rest under gravity compensation is NaN (mujoco-mjx 3.17); with it, finite.  When a new MJX
    gives a finite gradient unpatched, this test fails: remove the patch (hicjax/sim/scene.py)."""
    from hicjax.sim.scene import init_data, patch_mjx_line_search

    d0 = init_data(scene)
    g = dynamics.gravity(scene, d0.qpos[:7])
    # a fresh jit each call, so the patch's state at trace time decides (compiled, 6 s each; eager, 30 s)
    grad = lambda: jax.jit(jax.grad(lambda s: jnp.sum(mjx.step(scene.mx, d0.replace(ctrl=s * g)).qvel)))(
        jnp.float32(1.0))
    try:
        patch_mjx_line_search(False)
        unpatched = float(grad())
    finally:
        patch_mjx_line_search(True)
    assert np.isfinite(float(grad())), "the patched line search gives a finite gradient"
    assert not np.isfinite(unpatched), "MJX no longer needs the line-search patch: remove patch_mjx_line_search"


def test_simulated_model_rederives_the_inverse_weights_of_a_varied_probe(scene):
    """A probe 10 % heavier: the simulated model's body_invweight0 (a contact row's regularization, kept
    right for a scene with one) and dof_invweight0 (the joint limits') equal native MuJoCo's mj_setConst of the same varied model; the nominal
    variation leaves them at the compiled values."""
    import copy

    from hicjax.sim import physics, scenario

    var = scenario.nominal_variation()._replace(probe_mass=jnp.float32(1.1))
    mx_sim = jax.jit(lambda v: physics.simulated_model(scene, v))(var).mx
    mj = copy.deepcopy(scene.mj)
    pb = scene.ids.probe_body
    mj.body_mass[pb] *= 1.1
    mj.body_inertia[pb] *= 1.1
    mujoco.mj_setConst(mj, mujoco.MjData(mj))
    bodies, arm = np.array(physics.arm_bodies(scene)), np.array(scene.ids.arm_dof)
    assert abs(mj.body_invweight0[pb, 0] / scene.mj.body_invweight0[pb, 0] - 1) > 5e-3, "the variation matters"
    np.testing.assert_allclose(mx_sim.body_invweight0, mj.body_invweight0, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(mx_sim.dof_invweight0[arm], mj.dof_invweight0[arm], rtol=1e-4)
    w_nominal = physics.arm_invweights(scene.mx, bodies, arm)
    np.testing.assert_allclose(w_nominal[0], scene.mj.body_invweight0[bodies], rtol=1e-4, atol=1e-7)


def test_the_tissue_scales_with_the_neck_and_a_replay_needs_its_scene(scene):
    """The randomized neck stiffness scales the tissue's spring and its damping with √k (the damping ratio kept);
    a recording of another width (the scenes before 2026-12-25: 11 or 12 positions) is refused by name."""
    from hicjax.sim import physics, scenario
    from hicjax.sim.scene import scene_for_qpos

    from hicjax.core import config

    cfg = config.load(overrides={"scenario.neck_population": "stiff_neck", "scenario.neck_damping": 20.0})
    var = scenario.randomize(jax.random.PRNGKey(0), cfg.scenario)
    ts = physics.simulated_model(scene, var).tissue
    s = float(var.neck_stiffness)
    assert 3.6 <= s <= 8.4 and float(ts.k) == pytest.approx(1000.0 * s, rel=1e-6)
    assert float(ts.c) == pytest.approx(20.0 * np.sqrt(s), rel=1e-6), "the tissue's damping ratio is kept: c ∝ √k"
    assert float(scenario.nominal_variation().neck_damping) == config.Config().scenario.neck_damping == 10.0
    assert scene_for_qpos(scene.mj.nq) is scene
    with pytest.raises(ValueError, match="recorded with another scene"):
        scene_for_qpos(12)
