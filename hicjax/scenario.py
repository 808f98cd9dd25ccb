"""Randomized interaction timelines: the patient's motions, the doctor's hands, the scan path.

Each interaction type occurs at most once per rollout, with probability ``prob`` from the config; onset,
duration and magnitude are drawn uniformly from the config's ranges (distributions stated below).

Patient (the neck frame's pose; x along the neck, z up):
  push   the patient pushes the probe back along its axis: a force of `magnitude` N on the probe
         (the F/T sensor feels it as a rise of ᴱf_z, as in the paper's experiment 1).
  sway   lateral sway along y, `magnitude` m amplitude at 0.4 Hz.
  lean   the patient lifts toward the probe: +z by `magnitude` m, slow ramps (40 % of the duration); the
         scan path is in the neck frame, so the robot follows.
  turn   the head turns away: the neck shifts sideways by `magnitude` m (contact is lost), then back.
  sneeze a fast bump +z of `magnitude` m.
Doctor (left hand grasps; right hand approaches or contacts the elbow, link 4):
  grasp    the hand reaches the probe in 0.5 s, holds it through a spring-damper (300 N/m, 20 N s/m) and
           leads it `magnitude` m sideways and back over the duration, then lets go and leaves.
  approach the hand comes within `magnitude` m of the elbow's surface, stays, leaves.
  contact  the hand presses `magnitude` m into the elbow's surface through its soft tissue (2000 N/m).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax import dynamics, factors, modes
from hicjax.config import Config
from hicjax.scene import Scene

EVENTS = ("push", "sway", "lean", "turn", "sneeze", "grasp", "approach", "contact")
HAND_RADIUS = 0.04  # [m], the mocap spheres
GRASP_K, GRASP_C = 300.0, 20.0  # hand–probe coupling [N/m], [N s/m]
GRASP_OFFSET = 0.06  # [m] hand centre beside the TCP while holding it (hand radius + half the probe)
GRASP_REACH = 0.5  # [s] to reach the probe or leave it
TISSUE_K, TISSUE_C = 2000.0, 10.0  # the hand's soft tissue against a link [N/m], [N s/m]
SWAY_HZ = 0.4
ELBOW = 3  # chain index of link4


class Event(NamedTuple):
    """One interaction: on (bool), t0 onset [s], dur [s], mag (unit per type), side ±1."""

    on: jax.Array
    t0: jax.Array
    dur: jax.Array
    mag: jax.Array
    side: jax.Array


class Scenario(NamedTuple):
    """A rollout's interactions and scan path (a pytree of arrays; vmappable)."""

    events: dict
    path: modes.ScanPath
    lead_dir: jax.Array  # (3,) unit, world, horizontal direction the doctor leads the probe


class Geometry(NamedTuple):
    """Static geometry taken from the scene at the home pose (numpy)."""

    patient_p: np.ndarray  # (3,) neck frame origin [m]
    patient_quat: np.ndarray  # (4,)
    patient_R: np.ndarray  # (3, 3)
    park: np.ndarray  # (2, 3) parked hand positions
    elbow_p: np.ndarray  # (3,) link4 capsule centre at home
    elbow_radius: float
    lateral: np.ndarray  # (3,) unit horizontal normal of the arm's plane at home (toward +y)
    neck_radius: float
    neck_k: float  # nominal tissue spring [N/m]
    R_scan_n: np.ndarray  # (3, 3) TCP orientation in the neck frame at home
    link_geoms: tuple  # per link capsule: (chain index, local centre (3,), local axis (3,), half-length, radius)


def geometry(scene: Scene) -> Geometry:
    m, ids = scene.mj, scene.ids
    kin = dynamics.kinematics(scene, jnp.asarray(scene.q_home))
    pat = ids.patient_body
    quat = m.body_quat[pat]
    R = np.asarray(dynamics.quat_to_mat(jnp.asarray(quat)))
    links = []
    for k, g in enumerate(ids.link_geoms):
        Rg = np.asarray(dynamics.quat_to_mat(jnp.asarray(m.geom_quat[g])))
        links.append((k, m.geom_pos[g].copy(), Rg[:, 2].copy(), float(m.geom_size[g][1]), float(m.geom_size[g][0])))
    k_e = links[ELBOW]
    elbow = np.asarray(kin.frames_p[ELBOW]) + np.asarray(kin.frames_R[ELBOW]) @ k_e[1]
    u = elbow[:2] / np.linalg.norm(elbow[:2])
    return Geometry(
        patient_p=m.body_pos[pat].copy(), patient_quat=quat.copy(), patient_R=R,
        park=np.array([m.body_pos[b] for b in ids.hand_bodies]), elbow_p=elbow, elbow_radius=k_e[4],
        lateral=np.array([-u[1], u[0], 0.0]), neck_radius=float(m.geom_size[ids.neck_geom][0]),
        neck_k=float(m.jnt_stiffness[m.dof_jntid[ids.neck_dof]]),
        R_scan_n=R.T @ np.asarray(kin.R), link_geoms=tuple(links))


def preload_depth(cfg: Config, neck_k: float) -> float:
    """Depth [m] of the scan path below the neck surface such that the default stiffness law settles at the
    target force: f = (1 − a_f(f)) K1z (δ − f/k_neck)  ⇒  δ = f/k_neck + f / ((1 − a_f(f)) K1z); or
    scenario.path_depth when it is set (> 0): a path fixed independently of the gains, as tuning needs."""
    if cfg.scenario.path_depth > 0:
        return cfg.scenario.path_depth
    f = cfg.scenario.target_force
    fp = cfg.factors
    af = float(factors.a_f(jnp.asarray(f, float), factors.FactorParams(
        p=jnp.asarray(fp.p, float), r_h=0.0, r_b=0.0, r_p=0.0, x_top=0.0, x_bottom=0.0, f_0=jnp.asarray(fp.f_0, float), tau_0=0.0)))
    return f / neck_k + f / ((1.0 - af) * cfg.controller.K1g[2])


def sample_scenario(key: jax.Array, cfg: Config, geo: Geometry) -> Scenario:
    """Draws one scenario.  Jittable and vmappable over ``key``; ``cfg`` and ``geo`` are static."""
    sc = cfg.scenario
    keys = jax.random.split(key, len(EVENTS) + 2)
    events = {}
    for name, k in zip(EVENTS, keys):
        ev = getattr(sc, name)
        k_on, k_t0, k_d, k_m, k_s = jax.random.split(k, 5)
        u = lambda kk, lohi: jax.random.uniform(kk, (), minval=lohi[0], maxval=lohi[1])  # U(low, high)
        events[name] = Event(on=jax.random.uniform(k_on) < ev.prob, t0=u(k_t0, ev.onset), dur=u(k_d, ev.duration),
                             mag=u(k_m, ev.magnitude), side=jnp.where(jax.random.uniform(k_s) < 0.5, -1.0, 1.0))
    depth = preload_depth(cfg, geo.neck_k)
    n = 21
    x = jnp.linspace(-0.5 * sc.scan_length, 0.5 * sc.scan_length, n)
    p_path = jnp.stack([x, jnp.zeros(n), jnp.full(n, geo.neck_radius - depth)], axis=1)
    known_at = jax.random.uniform(keys[-2], (), minval=sc.known_at[0], maxval=sc.known_at[1])
    path = modes.ScanPath(p=p_path, R=jnp.asarray(geo.R_scan_n, float), T=jnp.asarray(sc.scan_T, float),
                          known_at=known_at, q1=jnp.asarray(0.0, float))
    ang = jax.random.uniform(keys[-1], (), minval=0.0, maxval=2 * np.pi)
    return Scenario(events=events, path=path, lead_dir=jnp.array([jnp.cos(ang), jnp.sin(ang), 0.0]))


def _smoothstep(x):
    x = jnp.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def window(ev: Event, t, ramp):
    """0 before, 1 inside [t0, t0 + dur] (smooth ramps of ``ramp`` s at each end), 0 after; 0 if off."""
    w = _smoothstep((t - ev.t0) / ramp) * _smoothstep((ev.t0 + ev.dur - t) / ramp)
    return jnp.where(ev.on, w, 0.0)


def patient_offset(sc: Scenario, t) -> jax.Array:
    """(3,) displacement of the neck frame, in the neck frame [m]."""
    e = sc.events
    sway = e["sway"].mag * jnp.sin(2 * np.pi * SWAY_HZ * (t - e["sway"].t0)) * window(e["sway"], t, 0.3)
    lean = e["lean"].mag * window(e["lean"], t, 0.4 * e["lean"].dur)
    turn = e["turn"].side * e["turn"].mag * window(e["turn"], t, 0.25)
    sneeze = e["sneeze"].mag * window(e["sneeze"], t, 0.5 * e["sneeze"].dur)
    return jnp.array([0.0, sway + turn, lean + sneeze])


class DoctorState(NamedTuple):
    """anchor: (3,) TCP position when the grasp began; grasped: () whether it has begun."""

    anchor: jax.Array
    grasped: jax.Array


def doctor_init() -> DoctorState:
    return DoctorState(anchor=jnp.zeros(3), grasped=jnp.bool_(False))


def hands(sc: Scenario, geo: Geometry, t, tcp, doc: DoctorState):
    """Hand positions and the grasp coupling.

    Returns (left (3,), right (3,), grasp weight w_g () in [0, 1] scaling the coupling, grasp target (3,)
    the TCP is pulled to, new DoctorState).
    """
    g = sc.events["grasp"]
    park_l, park_r = jnp.asarray(geo.park[0]), jnp.asarray(geo.park[1])
    t_rel = t - g.t0
    hold_start = GRASP_REACH
    hold = g.on & (t_rel >= hold_start) & (t_rel < hold_start + g.dur)
    start_now = hold & ~doc.grasped
    anchor = jnp.where(start_now, tcp, doc.anchor)
    grasped = doc.grasped | start_now
    beside = jnp.asarray(geo.lateral) * GRASP_OFFSET
    lead = sc.lead_dir * g.mag * jnp.sin(np.pi * jnp.clip((t_rel - hold_start) / g.dur, 0.0, 1.0))
    target = anchor + lead
    reach = _smoothstep(t_rel / GRASP_REACH)
    leave = _smoothstep((t_rel - hold_start - g.dur) / GRASP_REACH)
    hand_free = jnp.where(t_rel < hold_start, park_l + (tcp + beside - park_l) * reach,
                          target + beside + (park_l - target - beside) * leave)
    left = jnp.where(g.on & (t_rel >= 0), jnp.where(hold, target + beside, hand_free), park_l)
    w_g = jnp.where(hold, _smoothstep((t_rel - hold_start) / 0.1), 0.0)  # 0.1 s grip build-up

    a, c = sc.events["approach"], sc.events["contact"]
    lateral = jnp.asarray(geo.lateral)
    surface = HAND_RADIUS + geo.elbow_radius
    elbow = jnp.asarray(geo.elbow_p)
    near = elbow + a.side * lateral * (surface + a.mag)
    press = elbow + c.side * lateral * (surface - c.mag)
    w_a, w_c = window(a, t, 0.4), window(c, t, 0.3)
    right = jnp.where(w_c > 0, park_r + (press - park_r) * w_c, park_r + (near - park_r) * w_a)
    return left, right, w_g, target, DoctorState(anchor=anchor, grasped=grasped)


def _segment_point(c, axis, half, x):
    """Closest point to x (3,) on the segment c ± half·axis."""
    s = jnp.clip((x - c) @ axis, -half, half)
    return c + s * axis


def link_capsules(geo: Geometry, kin: dynamics.Kinematics):
    """World (centre (L, 3), axis (L, 3), half-length (L,), radius (L,)) of the link capsules."""
    cs, ax = [], []
    for k, c_loc, a_loc, _, _ in geo.link_geoms:
        cs.append(kin.frames_p[k] + kin.frames_R[k] @ c_loc)
        ax.append(kin.frames_R[k] @ a_loc)
    half = np.array([g[3] for g in geo.link_geoms])
    rad = np.array([g[4] for g in geo.link_geoms])
    return jnp.stack(cs), jnp.stack(ax), half, rad


def hand_link_distance(geo: Geometry, kin: dynamics.Kinematics, hand: jax.Array):
    """Least surface distance [m] from a hand sphere to the link capsules (negative when penetrating), and
    for that link: (chain index, the point on its surface nearest the hand, unit normal from link to hand)."""
    c, ax, half, rad = link_capsules(geo, kin)
    pts = jax.vmap(_segment_point, in_axes=(0, 0, 0, None))(c, ax, half, hand)
    vec = hand[None, :] - pts
    dist = jnp.sqrt(jnp.sum(vec**2, axis=1) + 1e-12)
    surf = dist - rad - HAND_RADIUS
    i = jnp.argmin(surf)
    n = vec[i] / dist[i]
    return surf[i], i, pts[i] + n * jnp.asarray(rad)[i], n


def _safe_norm(x: jax.Array) -> jax.Array:
    """‖x‖ with a zero (not NaN) derivative at x = 0."""
    sq = jnp.sum(x**2)
    return jnp.where(sq > 0, jnp.sqrt(jnp.where(sq > 0, sq, 1.0)), 0.0)


def interaction_torque(sc: Scenario, kin: dynamics.Kinematics, qd: jax.Array, t, hand_links, w_g, grasp_target):
    """The interaction forces on the robot.

    The patient's push and the doctor's grasp act on the probe, below the F/T sensor (which measures them,
    as the real one would); the hands' contacts act on the links.  ``hand_links``: hand_link_distance of
    each hand.
    Returns (force on the probe at the TCP (3,) [N], joint torque of the link contacts (7,) [N m],
    grasp force [N], doctor–link force [N]).
    """
    v_tcp = kin.J1[:3] @ qd
    push_ev = sc.events["push"]
    f_push = push_ev.mag * window(push_ev, t, 0.15) * (-kin.R[:, 2])  # back along the probe axis
    f_grasp = w_g * (GRASP_K * (grasp_target - kin.p) - GRASP_C * v_tcp)
    tau = jnp.zeros_like(qd)
    f_link = jnp.zeros(())
    for surf, i, x_c, n in hand_links:  # each hand against its nearest link: its tissue as a penalty spring
        Jc = dynamics.point_jacobian(kin, x_c, i)
        pen = jnp.maximum(-surf, 0.0)
        f_mag = jnp.where(pen > 0, jnp.maximum(TISSUE_K * pen + TISSUE_C * ((Jc @ qd) @ n), 0.0), 0.0)
        tau = tau - Jc.T @ (f_mag * n)
        f_link = f_link + f_mag
    return f_push + f_grasp, tau, _safe_norm(f_grasp), f_link


class ModelVariation(NamedTuple):
    """Per-rollout model randomization (scales of the nominal values), applied inside the rollout so that
    the rest of the MJX model stays a compile-time constant (passing a whole mjx.Model as a traced argument
    makes every step ~60× slower on the CPU: measured)."""

    neck_stiffness: jax.Array  # () × nominal
    probe_mass: jax.Array  # () × nominal (mass and inertia)
    joint_damping: jax.Array  # (7,) × nominal


def nominal_variation() -> ModelVariation:
    return ModelVariation(neck_stiffness=jnp.asarray(1.0, float), probe_mass=jnp.asarray(1.0, float),
                          joint_damping=jnp.ones(7, float))


def randomize(key: jax.Array) -> ModelVariation:
    """neck stiffness: U(0.7, 1.3)× nominal; probe mass and inertia: U(0.9, 1.1)×; joint damping: U(0.8, 1.2)×.
    The controller keeps the nominal model (scene.mx): the mismatch is part of the study."""
    k1, k2, k3 = jax.random.split(key, 3)
    return ModelVariation(neck_stiffness=jax.random.uniform(k1, (), minval=0.7, maxval=1.3),
                          probe_mass=jax.random.uniform(k2, (), minval=0.9, maxval=1.1),
                          joint_damping=jax.random.uniform(k3, (7,), minval=0.8, maxval=1.2))


def apply_variation(scene: Scene, var: ModelVariation):
    """The simulated mjx.Model: the nominal one with the variation's fields scaled."""
    mx, ids = scene.mx, scene.ids
    neck_j = int(scene.mj.dof_jntid[ids.neck_dof])
    arm = np.array(ids.arm_dof)
    return mx.replace(
        jnt_stiffness=mx.jnt_stiffness.at[neck_j].multiply(var.neck_stiffness),
        body_mass=mx.body_mass.at[ids.probe_body].multiply(var.probe_mass),
        body_inertia=mx.body_inertia.at[ids.probe_body].multiply(var.probe_mass),
        dof_damping=mx.dof_damping.at[arm].multiply(var.joint_damping),
    )
