"""The MuJoCo scene: loading, named ids and the initial state (randomization: scenario.py, physics.py).

The scene is our own MJCF (``assets/scene.xml``): a Franka Panda with torque motors, a wrist F/T sensor and
an ultrasound probe, a patient (a mocap body) and its neck (a capsule, a mocap body moved with it, whose soft
tissue is the probe–neck contact: ``tissue.py``), and the doctor's two hands as mocap spheres.  ``Scene`` holds
the native ``MjModel`` (for reference code and rendering), the ``mjx.Model`` (for everything traced) and the
integer ids the rest of hicjax needs, as static values.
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
from hicjax.sim import tissue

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
    hands = tuple(obj(B, n) for n in ("hand_left", "hand_right"))
    sens = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i): int(m.sensor_adr[i]) for i in range(m.nsensor)}
    patient, neck = obj(B, "patient"), obj(B, "neck")
    if m.body_mocapid[neck] < 0:
        raise ValueError("the scene's body 'neck' must be a mocap body (the neck's tissue is the probe–neck contact, "
                         "hicjax/sim/tissue.py; scenes before 2026-12-25 had it on slide joints)")
    return SceneIds(
        arm_qpos=tuple(int(m.jnt_qposadr[j]) for j in joints),
        arm_dof=tuple(int(m.jnt_dofadr[j]) for j in joints),
        tcp_site=obj(S, "tcp"),
        ft_site=obj(S, "ft_site"),
        neck_site=obj(S, "neck_frame"),
        probe_body=obj(B, "probe"),
        patient_body=patient,
        patient_mocap=int(m.body_mocapid[patient]),
        neck_body=neck,
        neck_mocap=int(m.body_mocapid[neck]),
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


def load_scene(path: str | None = None, *, solver_iterations: int | None = None, physics: str = "jax",
               warp_graph: str = "auto") -> Scene:
    """Loads the MJCF scene and builds its ``mjx.Model``.  The packaged scene is loaded once per process and
    solver setting and shared (so rollouts made from it share their compiles).

    Args:
      path: an MJCF file; the packaged ``assets/scene.xml`` when None.
      solver_iterations: override of ``opt.iterations`` (the XML has 1; more gives a converged solve of the
        joint limits but a while_loop that reverse-mode autodiff cannot go through).
      physics: MJX's implementation, "jax" or "warp" (MuJoCo Warp: no autodiff; needs warp-lang).
      warp_graph: MuJoCo Warp's CUDA-graph mode ("auto": MJX's default for the device; "none", "warp",
        "warp_staged", "warp_staged_ex").
    """
    if path is None:
        key = (bool(jax.config.jax_enable_x64), solver_iterations, physics, warp_graph)
        if key not in _PACKAGED:
            _PACKAGED[key] = _load(scene_path(), solver_iterations, physics, warp_graph)
        return _PACKAGED[key]
    return _load(path, solver_iterations, physics, warp_graph)


def scene_for_qpos(nq: int) -> Scene:
    """The packaged scene, checked to have positions ``nq`` wide, so that a recorded rollout replays in the model
    it ran in (the scenes before 2026-12-25 had the neck's tissue on slide joints: 11 or 12 positions)."""
    scene = load_scene()
    if scene.mj.nq != nq:
        raise ValueError(f"the recorded positions are {nq} wide, but the packaged scene has {scene.mj.nq}: the run "
                         f"was recorded with another scene (before 2026-12-25 the neck's tissue had joints of its "
                         f"own); rerun it to replay it")
    return scene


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


def _load(path: str, solver_iterations: int | None, physics: str = "jax", warp_graph: str = "auto") -> Scene:
    patch_mjx_line_search()
    try:
        mj = mujoco.MjModel.from_xml_path(path)
    except ValueError as e:  # mujoco raises ValueError for missing files and bad XML alike
        raise ValueError(f"could not load the scene {path!r}: {e}") from None
    if mj.npair or (mj.geom_contype | mj.geom_conaffinity).any():
        raise ValueError(f"the scene {path!r} has MuJoCo contacts: hicjax's scene has none (the neck's tissue and "
                         f"the hands' touches are forces it computes: hicjax/sim/tissue.py, humans.py), and a "
                         f"contact would count them twice")
    if solver_iterations is not None:
        if solver_iterations < 1:
            raise ValueError(f"solver_iterations must be >= 1, got {solver_iterations}")
        mj.opt.iterations = int(solver_iterations)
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


def warp_sizes(mj: mujoco.MjModel, worlds: int) -> dict:
    """MuJoCo Warp's buffers for ``worlds`` rollouts vmapped together: naconmax, the contact pool all worlds share
    (one: the scene has no MuJoCo contact, ``load_scene`` checks), and njmax, the constraint rows per world (every
    limited joint's row and the equality rows), rounded up to 8."""
    rows = int(mj.jnt_limited.sum()) + 6 * int(mj.neq)
    return {"naconmax": 1, "njmax": 8 * -(-max(rows, 1) // 8)}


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
    links = {n: float(m.body_mass[b]) for n, b in zip(ARM_LINKS, scene.ids.link_bodies)}
    return {
        "arm_dofs": N_ARM,
        "total_dofs": int(m.nv),
        "link_masses_kg": links,
        "arm_moving_mass_kg": float(sum(links.values())),
        "probe_mass_kg": scene.probe_mass,
        "torque_limits_Nm": [float(x) for x in m.actuator_ctrlrange[:, 1]],
        "joint_limits_rad": [[float(a), float(b)] for a, b in m.jnt_range[[m.dof_jntid[i] for i in scene.ids.arm_dof]]],
        "neck_tissue": {"stiffness_N_per_m": tissue.NECK_K, "friction": tissue.NECK_MU,
                        "slip_velocity_m_per_s": tissue.SLIP_V},
        "timestep_s": float(m.opt.timestep),
        "solver": f"{mujoco.mjtSolver(m.opt.solver).name.removeprefix('mjSOL_')} iterations={m.opt.iterations} ls_iterations={m.opt.ls_iterations}",
        "versions": {"jax": jax.__version__, "mujoco": mujoco.__version__, "mujoco-mjx": importlib.metadata.version("mujoco-mjx")},
        "devices": [str(dv) for dv in jax.devices()],
    }
