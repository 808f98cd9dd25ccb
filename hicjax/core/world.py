"""What a rollout is given: the scene (the models and their named ids), the geometry taken from it, a
rollout's sampled scenario (its interactions, the scan path, the model variation) and the static spec of the
compiled rollout.  Data types only, below every stage that uses them (``hicjax.sim``, ``hicjax.control``), as
MJX keeps its Model and Data in one types module."""

from __future__ import annotations

import contextlib
import dataclasses
import io
from typing import NamedTuple

import jax
import mujoco
import numpy as np

with contextlib.redirect_stdout(io.StringIO()):
    # mujoco.mjx prints "Failed to import warp" when the optional Warp backend is absent; users of
    # hicjax's JAX backend need not see it.
    from mujoco import mjx

BATCH_AXIS = "rollouts"  # the name of the vmapped axis of a batch of rollouts (cycle.batch)


def batch_size() -> int:
    """How many rollouts are vmapped together over BATCH_AXIS around the current trace (1 outside such a vmap): the
    worlds that MuJoCo Warp's contact pool, one for the whole batch, is shared by (``scene.init_data``)."""
    try:
        return int(jax.lax.axis_size(BATCH_AXIS))
    except NameError:  # the axis is not bound: one rollout
        return 1

@dataclasses.dataclass(frozen=True)
class SceneIds:
    """Integer ids into the model (all static Python ints / tuples)."""

    arm_qpos: tuple[int, ...]  # qpos addresses of joint1..joint7
    arm_dof: tuple[int, ...]  # dof addresses of joint1..joint7
    tcp_site: int  # probe tip (TCP), the main-task frame {E}
    ft_site: int  # wrist F/T sensor frame, at the flange
    neck_site: int  # neck frame (patient body frame)
    probe_body: int
    patient_body: int
    patient_mocap: int  # index into mocap_pos / mocap_quat
    neck_body: int  # the neck, a mocap body of its own; its xfrc_applied holds the probe's force on it (physics)
    neck_mocap: int
    hand_bodies: tuple[int, int]  # left, right
    hand_mocap: tuple[int, int]
    hand_geoms: tuple[int, int]
    link_bodies: tuple[int, ...]  # link1..link7
    link_geoms: tuple[int, ...]  # their capsules
    neck_geom: int
    probe_tip_geom: int
    ft_force_adr: int  # sensordata address of the 3 force components
    ft_torque_adr: int

@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Scene:
    """A loaded scene.  A pytree whose only traced leaf is ``mx``; ``mj`` and ``ids`` are static.

    Attributes:
      mx: the ``mjx.Model`` used by every traced function.
      mj: the native ``mujoco.MjModel`` (reference implementation, rendering, summaries).
      ids: named integer ids.
      q_home: (7,) home joint angles [rad] (keyframe "home").
      probe_mass: mass of the probe below the F/T sensor [kg], for weight compensation.
      tau_max: (7,) the arm's torque limits [N m] (its motors' ctrlrange).
    """

    mx: mjx.Model
    mj: mujoco.MjModel = dataclasses.field(metadata=dict(static=True))
    ids: SceneIds = dataclasses.field(metadata=dict(static=True))
    q_home: tuple[float, ...] = dataclasses.field(metadata=dict(static=True))
    probe_mass: float = dataclasses.field(metadata=dict(static=True))
    tau_max: tuple[float, ...] = dataclasses.field(metadata=dict(static=True))

class Geometry(NamedTuple):
    """Static geometry taken from the scene at the home pose (numpy)."""

    patient_p: np.ndarray  # (3,) neck frame origin [m]
    patient_quat: np.ndarray  # (4,)
    patient_R: np.ndarray  # (3, 3)
    park: np.ndarray  # (2, 3) parked hand positions
    elbow_p: np.ndarray  # (3,) link4 capsule centre at home
    elbow_radius: float
    lateral: np.ndarray  # (3,) unit horizontal normal of the arm's plane at home (toward +y)
    hand_radius: float  # [m], the hands' spheres
    probe_com: np.ndarray  # (3,) the probe's centre of mass in its body frame [m]
    neck_radius: float
    neck_ends: np.ndarray  # (2, 3) the neck capsule's axis end points in the neck frame [m]
    tip_ends: np.ndarray  # (2, 3) the probe tip capsule's axis end points in the probe's body frame [m]
    tip_radius: float  # [m]
    neck_k: float  # nominal tissue spring [N/m] (tissue.NECK_K)
    R_scan_n: np.ndarray  # (3, 3) TCP orientation in the neck frame at home
    link_geoms: tuple  # per link capsule: (chain index, local centre (3,), local axis (3,), half-length, radius)

class Event(NamedTuple):
    """One interaction: on (bool), t0 onset [s], dur [s], mag (unit per type), side ±1."""

    on: jax.Array
    t0: jax.Array
    dur: jax.Array
    mag: jax.Array
    side: jax.Array

class ScanPath(NamedTuple):
    """The scanning trajectory in the neck frame.

    Attributes:
      p: (N, 3) TCP positions [m] (already pushed into the neck by the pre-load depth).
      R: (3, 3) TCP orientation in the neck frame.
      T: () task time [s].  known_at: () time at which the trajectory becomes known [s].
      q1: () the scan's joint-1 set-point x2d [rad].
      depth: () how far the points lie below the neck's surface, along the probe axis [m] (the pre-load depth the
        controller designed, ``stiffness.design_depth``): recovery descends onto the surface from above it.
    """

    p: jax.Array
    R: jax.Array
    T: jax.Array
    known_at: jax.Array
    q1: jax.Array
    depth: jax.Array

class Scenario(NamedTuple):
    """A rollout's interactions and scan path (a pytree of arrays; vmappable)."""

    events: dict
    path: ScanPath
    lead_dir: jax.Array  # (3,) unit, world, horizontal direction the doctor leads the probe

class ModelVariation(NamedTuple):
    """Per-rollout model randomization (scales of the nominal values), applied inside the rollout
    (``physics.simulated_model``) so that the rest of the MJX model stays a compile-time constant (a whole
    mjx.Model as a traced argument made the CPU cycle several times slower: docs/performance.md)."""

    neck_stiffness: jax.Array  # () × nominal
    probe_mass: jax.Array  # () × nominal (mass and inertia)
    joint_damping: jax.Array  # (7,) × nominal
    neck_damping: jax.Array  # () [N s/m] the neck tissue's damping: scenario.neck_damping × √neck_stiffness

@dataclasses.dataclass(frozen=True)
class RolloutSpec:
    """The static part of a rollout (fixes shapes and code paths); ``plan.rollout_spec`` makes it."""

    steps: int
    stride: int
    dt: float  # [s] control period = the scene's timestep
    camera_period: int  # cycles
    camera_latency: int  # cycles
    ideal_tau_e: bool
    force_limit: float  # [N]
    inertia_damping: bool = False  # controller.damping is "lambda": the law computes Λ1^½
    remat: bool = False  # jax.checkpoint each cycle (reverse-mode gradients: memory of one carry per cycle)
    grad_window: int = 0  # > 0: truncated backpropagation, the carry's gradient is cut every this many cycles
    fold: bool = False  # the record folded over the whole rollout (T = 1): the metrics' accumulators only (sweeps)
