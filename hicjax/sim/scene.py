"""The MuJoCo scene: loading, named ids and the initial state (randomization: scenario.py, physics.py).

The scene is our own MJCF (``assets/scene.xml``): a Franka Panda with torque motors, a wrist F/T sensor and
an ultrasound probe, a patient (a mocap body) whose neck is a spring-mounted capsule driven with it, and the doctor's two
hands as mocap spheres.  ``Scene`` holds the native ``MjModel`` (for reference code and rendering), the
``mjx.Model`` (for everything traced) and the integer ids the rest of hicjax needs, as static values.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import importlib.resources
import io

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from hicjax.core.world import Scene, SceneIds, batch_size

with contextlib.redirect_stdout(io.StringIO()):
    # mujoco.mjx prints "Failed to import warp" when the optional Warp backend is absent; users of
    # hicjax's JAX backend need not see it.
    from mujoco import mjx
    from mujoco.mjx._src import solver as _mjx_solver

_LS_POINT_CREATE = _mjx_solver._LSPoint.create  # MJX's own, kept to undo the patch (tests)


def _ls_point_with_curvature_floor(cls, *args, **kwargs):
    p = _LS_POINT_CREATE.__func__(cls, *args, **kwargs)
    return p.replace(deriv_1=jnp.maximum(p.deriv_1, mujoco.mjMINVAL))


def patch_mjx_line_search(enable: bool = True) -> None:
    """Floors the second derivative of MJX's line-search point at mjMINVAL (1e-15); ``enable=False`` restores
    MJX's own.  ``load_scene`` applies it: it patches the private ``mujoco.mjx._src.solver._LSPoint.create``
    for the whole process, and is needed by mujoco-mjx 3.17.

    Why: when the warm start already solves the step (the arm at rest under gravity compensation), the
    search direction is ~0 and so is the curvature deriv_1; the Newton step −deriv_0/deriv_1 then has a
    tangent with deriv_1² underflowing float32 to 0 (∞ or NaN), which `improved * search * alpha` multiplies
    by 0: NaN tangents and cotangents from the first cycle of every rollout.  The floor changes no primal
    value of a non-degenerate step.  tests/test_scene.py tells when a new MJX no longer needs it."""
    _mjx_solver._LSPoint.create = classmethod(_ls_point_with_curvature_floor) if enable else _LS_POINT_CREATE


N_ARM = 7  # arm DOFs; qpos[:7], qvel[:7] and ctrl[:7] are the Panda's joints
ARM_LINKS = tuple(f"link{i}" for i in range(1, 8))
LINK_GEOMS = tuple(f"link{i}_geom" for i in range(1, 8))


def scene_path() -> str:
    """Path of the packaged MJCF file."""
    return str(importlib.resources.files("hicjax") / "assets" / "scene.xml")


def _ids(m: mujoco.MjModel) -> SceneIds:
    def obj(kind, name):
        i = mujoco.mj_name2id(m, kind, name)
        if i < 0:
            raise ValueError(f"scene has no {kind.name} named {name!r}")
        return i

    J, B, G, S = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_SITE
    joints = [obj(J, f"joint{i}") for i in range(1, 8)]
    neck_j = obj(J, "neck_z")
    drive = [obj(J, f"patient_{a}") for a in "xyz"]
    hands = tuple(obj(B, n) for n in ("hand_left", "hand_right"))
    sens = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i): int(m.sensor_adr[i]) for i in range(m.nsensor)}
    patient = obj(B, "patient")
    return SceneIds(
        arm_qpos=tuple(int(m.jnt_qposadr[j]) for j in joints),
        arm_dof=tuple(int(m.jnt_dofadr[j]) for j in joints),
        neck_qpos=int(m.jnt_qposadr[neck_j]),
        neck_dof=int(m.jnt_dofadr[neck_j]),
        tissue_joints=(neck_j,) + ((lat,) if (lat := mujoco.mj_name2id(m, J, "neck_y")) >= 0 else ()),
        patient_qpos=tuple(int(m.jnt_qposadr[j]) for j in drive),
        patient_dof=tuple(int(m.jnt_dofadr[j]) for j in drive),
        tcp_site=obj(S, "tcp"),
        ft_site=obj(S, "ft_site"),
        neck_site=obj(S, "neck_frame"),
        probe_body=obj(B, "probe"),
        patient_body=patient,
        patient_mocap=int(m.body_mocapid[patient]),
        hand_bodies=hands,
        hand_mocap=tuple(int(m.body_mocapid[h]) for h in hands),
        hand_geoms=tuple(obj(G, n) for n in ("hand_left", "hand_right")),
        link_bodies=tuple(obj(B, n) for n in ARM_LINKS),
        link_geoms=tuple(obj(G, n) for n in LINK_GEOMS),
        neck_geom=obj(G, "neck"),
        probe_tip_geom=obj(G, "probe_tip"),
        ft_force_adr=sens["ft_force"],
        ft_torque_adr=sens["ft_torque"],
    )


_PACKAGED: dict = {}  # the packaged scene, loaded once per process, float width and solver iterations


NECK_TISSUES = ("lateral", "axial")  # scenario.neck_tissue: the lateral spring neck_y kept or removed
FRICTION_CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
CONTACT_TIMECONST = 0.02  # [s] the packaged scene's probe–neck solref time constant (scenario.contact_timeconst)


def load_scene(path: str | None = None, *, solver_iterations: int | None = None, physics: str = "jax",
               warp_graph: str = "auto", neck_tissue: str = "lateral", friction_cone: str | None = None,
               contact_timeconst: float | None = None) -> Scene:
    """Loads the MJCF scene and builds its ``mjx.Model``.  The packaged scene is loaded once per process and
    solver setting and shared (so rollouts made from it share their compiles).

    Args:
      path: an MJCF file; the packaged ``assets/scene.xml`` when None.
      solver_iterations: override of ``opt.iterations`` (the XML has 1; more gives a converged contact
        solve but a while_loop that reverse-mode autodiff cannot go through).
      physics: MJX's implementation, "jax" or "warp" (MuJoCo Warp: no autodiff; needs warp-lang).
      warp_graph: MuJoCo Warp's CUDA-graph mode ("auto": MJX's default for the device; "none", "warp",
        "warp_staged", "warp_staged_ex").
      neck_tissue: "lateral", the scene as written (the neck's tissue springs along z and y); "axial", its
        lateral spring ``neck_y`` removed (the neck's flank rigid, as the scene was before 2026-12-22).
      friction_cone: "elliptic" or "pyramidal" in place of the file's ``opt.cone`` (None: the file's; the
        packaged scene's is pyramidal).
      contact_timeconst: the probe–neck pair's solref time constant [s] in place of the file's (None: the file's,
        0.02 in the packaged scene).
    """
    if neck_tissue not in NECK_TISSUES:
        raise ValueError(f"neck_tissue must be one of {list(NECK_TISSUES)}, got {neck_tissue!r}")
    if friction_cone is not None and friction_cone not in FRICTION_CONES:
        raise ValueError(f"friction_cone must be one of {list(FRICTION_CONES)}, got {friction_cone!r}")
    if path is None:  # the packaged file's own cone and time constant: one cache entry, one compile
        friction_cone = None if friction_cone == "pyramidal" else friction_cone
        contact_timeconst = None if contact_timeconst == CONTACT_TIMECONST else contact_timeconst
        args = (solver_iterations, physics, warp_graph, neck_tissue, friction_cone, contact_timeconst)
        key = (bool(jax.config.jax_enable_x64), *args)
        if key not in _PACKAGED:
            _PACKAGED[key] = _load(scene_path(), *args)
        return _PACKAGED[key]
    return _load(path, solver_iterations, physics, warp_graph, neck_tissue, friction_cone, contact_timeconst)


def scene_for_qpos(nq: int) -> Scene:
    """The packaged scene whose positions are ``nq`` wide, so that a recorded rollout replays in the model it ran
    in (the axial tissue's has one position fewer than the lateral's; rollouts recorded before 2026-12-22 are
    axial)."""
    for tissue in NECK_TISSUES:
        scene = load_scene(neck_tissue=tissue)
        if scene.mj.nq == nq:
            return scene
    raise ValueError(f"the recorded positions are {nq} wide, but the packaged scene has "
                     f"{[load_scene(neck_tissue=t).mj.nq for t in NECK_TISSUES]} ({list(NECK_TISSUES)}): the run "
                     f"was recorded with another scene")


_JAX_MODELS: dict = {}  # id(native model) -> (the native model, kept alive with its id, its mjx.Model on JAX)


def jax_model(scene: Scene) -> mjx.Model:
    """The scene's model on MJX's JAX implementation, for a scene whose physics runs on MuJoCo Warp (the simulated
    model's inverse weights come from MJX's JAX kinematics).  Made when the scene is loaded, outside any trace, and
    evaluated eagerly if first asked for inside one: a model made inside a trace would hold that trace's values,
    which the next trace of the rollout would close over (the sweep's eval_shape-then-compile path failed with
    "compiled for 1293 inputs but called with 118", measured)."""
    key = id(scene.mj)
    if key not in _JAX_MODELS:
        with jax.ensure_compile_time_eval():
            _JAX_MODELS[key] = (scene.mj, mjx.put_model(scene.mj))
    return _JAX_MODELS[key][1]


def is_warp(scene: "Scene") -> bool:
    """Whether the scene simulates with MuJoCo Warp."""
    return scene.mx.impl == mjx.Impl.WARP


def _put_model(mj: mujoco.MjModel, physics: str, warp_graph: str) -> mjx.Model:
    if physics == "jax":
        return mjx.put_model(mj)
    if physics != "warp":
        raise ValueError(f"physics must be 'jax' or 'warp', got {physics!r}")
    from mujoco.mjx import warp as mjx_warp

    if not mjx_warp.WARP_INSTALLED:
        raise ValueError("run.physics: warp needs the warp-lang package: pip install 'hicjax[warp]' (or set "
                         "run.physics: jax)")
    if warp_graph == "auto":
        return mjx.put_model(mj, impl="warp")
    mode = getattr(mjx_warp.types.GraphMode, warp_graph.upper(), None)
    if mode is None:
        raise ValueError(f"warp_graph must be one of auto, none, warp, warp_staged, warp_staged_ex, got {warp_graph!r}")
    return mjx.put_model(mj, impl="warp", graph_mode=mode)


def _load(path: str, solver_iterations: int | None, physics: str = "jax", warp_graph: str = "auto",
          neck_tissue: str = "lateral", friction_cone: str | None = None, contact_timeconst: float | None = None
          ) -> Scene:
    patch_mjx_line_search()
    try:
        spec = mujoco.MjSpec.from_file(path)
    except ValueError as e:  # mujoco raises ValueError for missing files and bad XML alike
        raise ValueError(f"could not load the scene {path!r}: {e}") from None
    lateral = spec.joint("neck_y")
    if neck_tissue == "lateral" and lateral is None:
        raise ValueError(f"the scene {path!r} has no lateral tissue joint 'neck_y': load it with "
                         f"neck_tissue='axial' (scenario.neck_tissue: axial)")
    if neck_tissue == "axial" and lateral is not None:
        spec.delete(lateral)
    axial = spec.joint("neck_z")
    if neck_tissue == "lateral" and axial is not None and (
            lateral.stiffness[0] != axial.stiffness[0] or lateral.damping[0] != axial.damping[0]):
        # humans.compliant_probe rests the counterfactual probe on neck_z's spring along any contact normal
        raise ValueError(f"the scene {path!r}: the lateral tissue joint neck_y must have neck_z's stiffness and "
                         f"damping (humans.compliant_probe assumes one tissue), got {lateral.stiffness[0]:g} and "
                         f"{lateral.damping[0]:g} against {axial.stiffness[0]:g} and {axial.damping[0]:g}")
    mj = spec.compile()
    if solver_iterations is not None:
        if solver_iterations < 1:
            raise ValueError(f"solver_iterations must be >= 1, got {solver_iterations}")
        mj.opt.iterations = int(solver_iterations)
    if friction_cone is not None:
        mj.opt.cone = FRICTION_CONES[friction_cone]
    if contact_timeconst is not None:
        pair = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_PAIR, "probe_neck")
        if pair < 0:
            raise ValueError(f"the scene {path!r} has no contact pair 'probe_neck' whose time constant to set")
        if not contact_timeconst >= 2 * mj.opt.timestep:  # MuJoCo would clamp it to 2 timesteps and not say
            raise ValueError(f"contact_timeconst must be at least 2 timesteps ({2 * mj.opt.timestep:g} s), got "
                             f"{contact_timeconst!r}")
        mj.pair_solref[pair, 0] = contact_timeconst
    ids = _ids(mj)
    key = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_KEY, "home")
    q_home = tuple(float(x) for x in mj.key_qpos[key][list(ids.arm_qpos)])
    probe_mass = float(mj.body_subtreemass[ids.probe_body])
    tau_max = tuple(float(x) for x in mj.actuator_ctrlrange[:N_ARM, 1])
    scene = Scene(mx=_put_model(mj, physics, warp_graph), mj=mj, ids=ids, q_home=q_home, probe_mass=probe_mass,
                  tau_max=tau_max)
    if physics == "warp":
        jax_model(scene)
    return scene


CONTACTS_PER_PAIR = 2  # the most contacts MuJoCo makes for one pair of the scene's (capsule–capsule) pairs


def warp_sizes(mj: mujoco.MjModel, worlds: int) -> dict:
    """MuJoCo Warp's buffers for ``worlds`` rollouts vmapped together: naconmax, the contact pool all worlds share
    (the scene's explicit pairs, CONTACTS_PER_PAIR each, per world × worlds), and njmax, the constraint rows per
    world (each contact's 2 (condim − 1) rows of a pyramidal cone, at least the condim rows of an elliptic one;
    every limited joint's row; the equality rows), rounded up to 8.  MJX's default pool, 48 contacts for the whole batch, dropped the contacts of every world past the 24th
    in contact (and said so only in a printed warning)."""
    contacts = CONTACTS_PER_PAIR * int(mj.npair)
    rows = contacts * 2 * (int(max(mj.pair_dim.max(initial=1), 1)) - 1) + int(mj.jnt_limited.sum()) + 6 * int(mj.neq)
    return {"naconmax": max(contacts * worlds, 1), "njmax": 8 * -(-max(rows, 1) // 8)}


def init_data(scene: Scene, q: jax.Array | None = None, qd: jax.Array | None = None, worlds: int | None = None
              ) -> mjx.Data:
    """The initial ``mjx.Data`` with the arm at ``q`` (default: home) and velocity ``qd`` (default: 0).

    Type-stable: every leaf has the dtype, shape and weak-type flag that ``mjx.step`` returns, so a jitted
    function fed first with this and then with a step's output compiles once.  Jittable and vmappable.  Under
    MuJoCo Warp the buffers are sized for ``worlds`` rollouts (``warp_sizes``; default: as many as are vmapped
    together over ``world.BATCH_AXIS`` around the call, ``world.batch_size``).
    """
    if is_warp(scene):
        d = mjx.make_data(scene.mj, impl="warp", **warp_sizes(scene.mj, batch_size() if worlds is None else worlds))
    else:
        d = mjx.make_data(scene.mx)
    q = jnp.asarray(scene.q_home if q is None else q, dtype=d.qpos.dtype)
    qpos = d.qpos.at[np.array(scene.ids.arm_qpos)].set(q)
    qvel = d.qvel
    if qd is not None:
        qvel = qvel.at[np.array(scene.ids.arm_dof)].set(jnp.asarray(qd, dtype=d.qvel.dtype))
    d = d.replace(qpos=qpos, qvel=qvel)
    out_types = jax.eval_shape(mjx.step, scene.mx, d)
    return jax.tree_util.tree_map(lambda x, t: jnp.asarray(x, dtype=t.dtype), d, out_types)


# MuJoCo Warp's OverflowType bits of a buffer that ran out (what did not fit was skipped): NEFC, NJMAX_NNZ,
# BROADPHASE, NARROWPHASE, CCD, HFIELD, CONTACT_MATCH, NVMAX, EPA_HORIZON (bits 0–8) and TACTILE (bit 11); not
# ITERATIONS and LS_ITERATIONS (bits 9, 10), which only say the solver used every iteration it was given (always,
# at the scene's one iteration)
BUFFER_OVERFLOWS = 0x1FF | 1 << 11


def overflow(scene: Scene, d: mjx.Data) -> jax.Array:
    """() int32: the bits of MuJoCo Warp's overflow mask of this world's last step that say a buffer ran out
    (BUFFER_OVERFLOWS: the step skipped what did not fit, so it is not the physics); always 0 on MJX's JAX
    implementation, whose buffers are sized to the scene."""
    if not is_warp(scene):
        return jnp.zeros((), jnp.int32)
    return d._impl.overflow.astype(jnp.int32) & BUFFER_OVERFLOWS


def summary(scene: Scene) -> dict:
    """A plain-data description of the scene (``hicjax scene`` prints it)."""
    m = scene.mj
    name = lambda kind, i: mujoco.mj_id2name(m, kind, i)
    links = {n: float(m.body_mass[b]) for n, b in zip(ARM_LINKS, scene.ids.link_bodies)}
    pairs = [f"{name(mujoco.mjtObj.mjOBJ_GEOM, m.pair_geom1[i])}-{name(mujoco.mjtObj.mjOBJ_GEOM, m.pair_geom2[i])}"
             for i in range(m.npair)]
    return {
        "arm_dofs": N_ARM,
        "total_dofs": int(m.nv),
        "link_masses_kg": links,
        "arm_moving_mass_kg": float(sum(links.values())),
        "probe_mass_kg": scene.probe_mass,
        "torque_limits_Nm": [float(x) for x in m.actuator_ctrlrange[:, 1]],
        "joint_limits_rad": [[float(a), float(b)] for a, b in m.jnt_range[[m.dof_jntid[i] for i in scene.ids.arm_dof]]],
        "contact_pairs": pairs,
        "timestep_s": float(m.opt.timestep),
        "solver": f"{mujoco.mjtSolver(m.opt.solver).name.removeprefix('mjSOL_')} iterations={m.opt.iterations} ls_iterations={m.opt.ls_iterations}",
        "versions": {"jax": jax.__version__, "mujoco": mujoco.__version__, "mujoco-mjx": importlib.metadata.version("mujoco-mjx")},
        "devices": [str(dv) for dv in jax.devices()],
    }
