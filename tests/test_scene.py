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


def _press_neck(scene, force_n, steps=3000):
    """Native MuJoCo: hold the probe vertical over the neck and push down with force_n [N] at the TCP.

    Returns (indentation [m], contact normal force [N]).  The indentation is the neck surface's
    displacement (its spring) plus the contact penetration.
    """
    m, d = scene.mj, _pressed(scene, force_n, steps)
    mujoco.mj_forward(m, d)
    assert d.ncon == 1
    f = np.zeros(6)
    mujoco.mj_contactForce(m, d, 0, f)
    return -d.qpos[scene.ids.neck_qpos] + max(-d.contact[0].dist, 0.0), f[0]


def _pressed(scene, force_n, steps):
    """The native MjData after ``steps`` of ``_press_neck``'s push (its last torque in ctrl)."""
    m = scene.mj
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    tcp = scene.ids.tcp_site
    xy_target = np.array([0.5, 0.0])  # above the neck axis
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    d_static = mujoco.MjData(m)  # same q, zero velocity: qfrc_bias = g(q)
    for _ in range(steps):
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
        tau = g + Jp.T @ F + Jr.T @ (100 * w_err - 5 * Jr @ d.qvel[:7]) - 5 * d.qvel[:7]
        d.ctrl[:] = tau
        d.qpos[list(scene.ids.patient_qpos)], d.qvel[list(scene.ids.patient_dof)] = 0.0, 0.0  # the patient at rest
        mujoco.mj_step(m, d)
    return d


def test_the_elliptic_contact_in_one_newton_iteration_matches_native_mujoco_at_convergence():
    """scenario.friction_cone: elliptic.  The probe pressed on the neck at 12 N, then the neck moving under it as in
    a head turn (sideways at 0.1 and 0.3 m/s), a sneeze (into the probe at 0.15 m/s) and both: one step of MJX with
    the scene's single Newton iteration gives native MuJoCo's contact force at convergence (200 iterations) to
    2 mN and the arm's accelerations to 0.01 rad/s².  At the onset of sliding along the neck's axis (0.1 m/s, the
    friction at the cone's edge) one iteration is not converged: 7 rad/s² off on the wrist for that cycle, in
    native MuJoCo as in MJX; two iterations converge (scenario.solver_iterations).  At the scene's solref the
    cone's contact is 22 times softer along its normal than the pyramid's: 4 mm of penetration at 10 N, not
    0.18 mm; at a 3 ms time constant 0.19 mm."""
    scene = hicjax.load_scene(friction_cone="elliptic")
    m, ids = scene.mj, scene.ids
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.iterations == 1
    penetration = lambda s: _press_neck(s, 10.0)[0] - 10.0 / 1000.0  # the tissue's spring: 1,000 N/m
    assert 3.5e-3 < penetration(scene) < 4.5e-3
    assert 0.15e-3 < penetration(hicjax.load_scene()) < 0.22e-3  # the pyramid's
    assert 0.15e-3 < penetration(hicjax.load_scene(friction_cone="elliptic", contact_timeconst=0.003)) < 0.22e-3
    d = _pressed(scene, 12.0, 3000)
    converged = copy.deepcopy(m)
    converged.opt.iterations, converged.opt.tolerance, converged.opt.ls_iterations = 200, 1e-12, 50
    two = copy.deepcopy(m)
    two.opt.iterations = 2
    step = jax.jit(lambda dx: mjx.step(scene.mx, dx))
    neck = [*ids.patient_dof[:2], ids.neck_dof]  # the contact's force on the neck (sensing.neck_contact)

    def after(model, v):
        dn = copy.deepcopy(d)
        dn.qvel[list(ids.patient_dof)] = v
        start = copy.deepcopy(dn)
        mujoco.mj_step(model, dn)
        return start, dn

    for v in ([0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.3, 0.0], [0.0, 0.0, 0.15], [0.0, 0.2, 0.15]):
        start, ref = after(converged, v)
        assert np.linalg.norm(ref.qfrc_constraint[neck]) > 11.5, v  # in contact, pressed
        ours = step(mjx.put_data(m, start))
        np.testing.assert_allclose(np.asarray(ours.qfrc_constraint)[neck], ref.qfrc_constraint[neck], atol=2e-3,
                                   err_msg=str(v))
        np.testing.assert_allclose(np.asarray(ours.qacc)[:7], ref.qacc[:7], atol=1e-2, err_msg=str(v))
    slide = [0.1, 0.0, 0.0]
    start, ref = after(converged, slide)
    assert abs(ref.qfrc_constraint[ids.patient_dof[0]]) == pytest.approx(0.2 * abs(ref.qfrc_constraint[ids.neck_dof]),
                                                                         rel=1e-3)  # sliding: on the cone (μ = 0.2)
    ours = step(mjx.put_data(m, start))
    assert np.abs(np.asarray(ours.qacc)[:7] - ref.qacc[:7]).max() > 1.0  # one iteration: not converged
    np.testing.assert_allclose(after(two, slide)[1].qacc[:7], ref.qacc[:7], atol=1e-3)


def test_neck_calibration(scene):
    """A quasi-static 10 N push of the probe into the neck indents it 5-15 mm."""
    indent, fn = _press_neck(scene, 10.0)
    assert abs(fn - 10.0) < 0.2
    assert 0.005 <= indent <= 0.015, f"indentation {indent * 1e3:.1f} mm at 10 N"


def test_the_neck_moves_with_the_patient_in_mjx_as_in_native_mujoco(scene, forward):
    """MJX moves a mocap body but not the bodies below it (native MuJoCo does); so the neck rides on driven joints.
    A lean of 15 mm and a sideways shift of 10 mm in the neck frame move the neck's geometry the same in MJX and
    native MuJoCo; the patient's mocap body itself moves in MJX."""

    m, ids = scene.mj, scene.ids
    offset = np.array([0.0, 0.010, 0.015])  # neck frame
    d = mujoco.MjData(m)
    d.qpos[list(ids.patient_qpos)] = offset
    mujoco.mj_forward(m, d)
    d0 = hicjax.init_data(scene)  # the arm at home: it does not move the neck
    dx = forward(d0.replace(qpos=d0.qpos.at[np.array(ids.patient_qpos)].set(offset)))
    rest = mujoco.MjData(m)
    mujoco.mj_forward(m, rest)
    moved = d.geom_xpos[ids.neck_geom] - rest.geom_xpos[ids.neck_geom]
    R = rest.xmat[ids.patient_body].reshape(3, 3)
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
    assert "87, 87, 87, 87, 12, 12, 12" in out and "contact pairs: probe_tip-neck" in out
    assert main(["scene", "--scene", "/does/not/exist.xml"]) == 2
    assert "could not load the scene" in capsys.readouterr().err


def test_a_scene_file_without_the_lateral_tissue_loads_as_axial_and_a_mismatched_one_is_refused(tmp_path, capsys):
    from hicjax.cli import main
    from hicjax.sim.scene import scene_path

    xml = open(scene_path()).read()
    line = next(ln for ln in xml.splitlines(keepends=True) if 'name="neck_y"' in ln)
    old = tmp_path / "old.xml"
    old.write_text(xml.replace(line, ""))
    with pytest.raises(ValueError, match="neck_tissue='axial'"):
        hicjax.load_scene(str(old))
    assert main(["scene", "--scene", str(old)]) == 0, "hicjax scene describes it as it is"
    assert "(11 in all" in capsys.readouterr().out
    odd = tmp_path / "odd.xml"
    odd.write_text(xml.replace(line, line.replace('stiffness="1000"', 'stiffness="3000"')))
    with pytest.raises(ValueError, match="must have neck_z's stiffness"):
        hicjax.load_scene(str(odd))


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
    """A probe 10 % heavier: the simulated model's body_invweight0 (the contact rows' regularization) and
    dof_invweight0 (the joint limits') equal native MuJoCo's mj_setConst of the same varied model; the nominal
    variation leaves them at the compiled values."""
    import copy

    from hicjax.sim import physics, scenario

    var = scenario.nominal_variation()._replace(probe_mass=jnp.float32(1.1))
    mx_sim = jax.jit(lambda v: physics.simulated_model(scene, v))(var)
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


def _push_flank(scene, force_n, steps=2000):
    """Native MuJoCo: the patient at rest (its driven slides held), a force_n [N] push on the neck body along the
    neck frame's y (sideways, as a turning neck meets the probe's flank), the arm away.  Returns the neck
    body's sideways displacement [m]."""
    m = scene.mj
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    neck = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "neck")
    mujoco.mj_forward(m, d)
    y = d.site_xmat[scene.ids.neck_site].reshape(3, 3)[:, 1]  # the neck frame's y in the world
    p0 = d.xpos[neck].copy()
    for _ in range(steps):
        d.qpos[list(scene.ids.patient_qpos)], d.qvel[list(scene.ids.patient_dof)] = 0.0, 0.0
        d.xfrc_applied[neck, :3] = force_n * y
        mujoco.mj_step(m, d)
    return float((d.xpos[neck] - p0) @ y)


def test_the_neck_tissue_yields_sideways_and_the_axial_scene_keeps_the_flank_rigid(scene):
    """The lateral tissue spring: a 10 N sideways push moves the neck 10 mm (k = 1000 N/m, as along z); with
    scenario.neck_tissue: axial the flank is rigid (the driven slides only) and the model is the one without
    neck_y; the randomized neck stiffness scales both springs."""
    from hicjax.sim import physics, scenario

    assert abs(_push_flank(scene, 10.0) - 0.010) < 2e-4
    axial = hicjax.load_scene(neck_tissue="axial")
    assert axial.mj.nq == scene.mj.nq - 1 and len(axial.ids.tissue_joints) == 1
    # bit for bit the scene written without the neck_y element (the file as it was before that joint)
    from hicjax.sim.scene import scene_path

    xml = open(scene_path()).read()
    line = next(ln for ln in xml.splitlines(keepends=True) if 'name="neck_y"' in ln)
    before = mujoco.MjModel.from_xml_string(xml.replace(line, ""))
    arrays = [k for k in dir(before) if not k.startswith("_") and isinstance(getattr(before, k), np.ndarray)]
    assert len(arrays) > 100
    for k in arrays:
        np.testing.assert_array_equal(getattr(axial.mj, k), getattr(before, k), err_msg=k)
    assert abs(_push_flank(axial, 10.0)) < 2e-4
    var = scenario.nominal_variation()._replace(neck_stiffness=jnp.float32(1.3))
    k = np.asarray(physics.simulated_model(scene, var).jnt_stiffness)[list(scene.ids.tissue_joints)]
    np.testing.assert_allclose(k, [1300.0, 1300.0], rtol=1e-6)
    dofs = list(scene.mj.jnt_dofadr[list(scene.ids.tissue_joints)])
    c = np.asarray(physics.simulated_model(scene, var).dof_damping)[dofs]
    np.testing.assert_allclose(c, np.sqrt(1.3) * scene.mj.dof_damping[dofs], rtol=1e-6,
                               err_msg="the tissue's damping ratio is kept: c ∝ √k")
    with pytest.raises(ValueError, match="neck_tissue must be one of"):
        hicjax.load_scene(neck_tissue="soft")
    from hicjax.sim.scene import scene_for_qpos

    assert scene_for_qpos(scene.mj.nq) is scene and scene_for_qpos(axial.mj.nq) is axial, "a replay's model"
    with pytest.raises(ValueError, match="recorded with another scene"):
        scene_for_qpos(5)


# two successive recorded positions (qpos: arm, patient x/y/z, neck_z, neck_y) of rollout 794 of seed 20261226 on
# the lateral scene while scanning at 12 N, the second the cycle whose probe–neck force is 0
# (docs/runs/2026-12-22-cpu-tissue/flank-cycles.csv.xz)
FLICKER_QPOS = (
    [-9.339732059743255e-05, -0.016507381573319435, -0.03247477114200592, -2.3505165576934814, -0.000753236236050725,
     2.332507371902466, -0.032051488757133484, 1.1185180559536434e-10, -0.01025362592190504, -1.2315360287118438e-08,
     -0.01423910167068243, -0.010037454776465893],
    [-9.214952297043055e-05, -0.01664072647690773, -0.0324741005897522, -2.3505301475524902, -0.0007575099007226527,
     2.332385301589966, -0.032047782093286514, 1.1365262897466977e-10, -0.009833177551627159, -1.243053660004989e-08,
     -0.014452438801527023, -0.009999589994549751])


def test_a_one_cycle_contact_drop_out_is_a_separation_native_mujoco_computes_too(scene, forward):
    """The lateral scene's one-cycle drop-outs of the probe–neck force (recorded with the pyramidal friction cone,
    before 2026-12-24): at the recorded positions the probe and the neck are in contact (a few µm deep), then 0.1 mm
    apart, in MJX's collision as in native MuJoCo's — the scene's
    dynamics part them, not a missed collision."""
    m = scene.mj
    pair = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in ("probe_tip", "neck")}
    d0 = hicjax.init_data(scene)
    dists = []
    for q in FLICKER_QPOS:
        d = mujoco.MjData(m)
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        nat = [d.contact[i].dist for i in range(d.ncon) if {d.contact[i].geom1, d.contact[i].geom2} == pair]
        c = forward(d0.replace(qpos=jnp.asarray(q, d0.qpos.dtype)))._impl.contact
        ours = [float(x) for x, g in zip(np.asarray(c.dist), np.asarray(c.geom)) if set(g.tolist()) == pair]
        assert len(ours) == 1
        dists.append((nat, ours[0]))
    (nat0, ours0), (nat1, ours1) = dists
    assert len(nat0) == 1 and -1e-5 < nat0[0] < 0 and ours0 == pytest.approx(nat0[0], abs=1e-6)
    assert nat1 == [] and 0.9e-4 < ours1 < 1.3e-4, "apart by 0.1 mm: no contact in native MuJoCo (margin 0)"
