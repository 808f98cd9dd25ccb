"""Randomized scenarios: which interactions happen, when and how strongly, the scan path, the model
variation and the sensor-noise keys of every rollout (sampling only; ``humans`` says what each interaction
does and moves the people).

Each interaction type (``config.EVENTS``: the patient's push, sway, lean, turn and sneeze, the doctor's grasp,
approach and contact) occurs at most once per rollout, with probability ``prob`` from the config; its onset,
duration and magnitude are drawn uniformly from the config's [low, high] ranges, and a side ±1 with equal
probability.  The scan path becomes known at a time drawn uniformly from ``scenario.known_at``; the doctor
leads a grasped probe along a horizontal direction drawn uniformly in angle.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core.config import EVENTS, Config
from hicjax.core.sections import ScenarioCfg
from hicjax.core.world import Event, Geometry, ModelVariation, ScanPath, Scenario, Scene
from hicjax.sim import dynamics, tissue

ELBOW = 3  # chain index of link4, the link the doctor's right hand approaches


def lateral(x):
    """(3,) the unit horizontal normal of the vertical plane through the base's z axis and the point x (3,),
    toward +y for a point on +x: the side direction of the arm's plane.  NumPy in, NumPy out (float64
    geometry); JAX in, JAX out (traced)."""
    xp = np if isinstance(x, np.ndarray) else jnp
    u = x[:2] / (x[0] ** 2 + x[1] ** 2) ** 0.5
    return xp.array([-u[1], u[0], 0.0])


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

    def ends(g):  # a capsule's axis end points in its body's frame (2, 3)
        axis = np.asarray(dynamics.quat_to_mat(jnp.asarray(m.geom_quat[g])))[:, 2] * m.geom_size[g][1]
        return np.stack([m.geom_pos[g] - axis, m.geom_pos[g] + axis])

    if not (np.allclose(m.body_quat[ids.neck_body], quat) and np.allclose(m.body_pos[ids.neck_body], m.body_pos[pat])):
        raise ValueError("the scene's neck body must have the patient's pose (its mocap pose is the patient's moved by "
                         "the neck's displacement)")
    elbow = np.asarray(kin.frames_p[ELBOW]) + np.asarray(kin.frames_R[ELBOW]) @ k_e[1]
    return Geometry(
        patient_p=m.body_pos[pat].copy(), patient_quat=quat.copy(), patient_R=R,
        park=np.array([m.body_pos[b] for b in ids.hand_bodies]), elbow_p=elbow, elbow_radius=k_e[4],
        lateral=lateral(elbow), hand_radius=float(m.geom_size[ids.hand_geoms[0]][0]),
        probe_com=m.body_ipos[ids.probe_body].copy(), neck_radius=float(m.geom_size[ids.neck_geom][0]),
        neck_ends=ends(ids.neck_geom), tip_ends=ends(ids.probe_tip_geom),
        tip_radius=float(m.geom_size[ids.probe_tip_geom][0]), neck_k=tissue.NECK_K,
        R_scan_n=R.T @ np.asarray(kin.R), link_geoms=tuple(links))


def at_depth(sc: "Scenario", depth) -> "Scenario":
    """The scenario with its scan path lowered by ``depth`` [m] (sample_scenario draws it at the surface minus
    scenario.path_depth)."""
    return sc._replace(path=sc.path._replace(p=sc.path.p.at[..., 2].add(-depth), depth=sc.path.depth + depth))


def _side(u: jax.Array) -> jax.Array:
    """±1 from a uniform draw u, in u's dtype and not weakly typed: a scenario that went through the host (a
    sweep's stacked scenarios) must trace to the same program as one drawn on the device."""
    one = jnp.ones_like(u)
    return jnp.where(u < 0.5, -one, one)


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
                             mag=u(k_m, ev.magnitude), side=_side(jax.random.uniform(k_s)))
    depth = sc.path_depth  # 0: the rollout sets the designed depth from its own parameters (stiffness.design_depth)
    n = 21
    x = jnp.linspace(-0.5 * sc.scan_length, 0.5 * sc.scan_length, n)
    p_path = jnp.stack([x, jnp.zeros(n), jnp.full(n, geo.neck_radius - depth)], axis=1)
    known_at = jax.random.uniform(keys[-2], (), minval=sc.known_at[0], maxval=sc.known_at[1])
    path = ScanPath(p=p_path, R=jnp.asarray(geo.R_scan_n, float), T=jnp.asarray(sc.scan_T, float),
                    known_at=known_at, q1=jnp.asarray(0.0, float), depth=jnp.asarray(depth, float))
    ang = jax.random.uniform(keys[-1], (), minval=0.0, maxval=2 * np.pi)
    return Scenario(events=events, path=path, lead_dir=jnp.array([jnp.cos(ang), jnp.sin(ang), 0.0]))


def nominal_variation(neck_damping: float | None = None) -> ModelVariation:
    """The nominal model; the tissue's damping ``neck_damping`` [N s/m] (default: scenario.neck_damping's)."""
    c = ScenarioCfg().neck_damping if neck_damping is None else neck_damping
    return ModelVariation(neck_stiffness=jnp.asarray(1.0, float), probe_mass=jnp.asarray(1.0, float),
                          joint_damping=jnp.ones(7, float), neck_damping=jnp.asarray(c, float))


def neck_stiffness(key: jax.Array, sc) -> jax.Array:
    """() the neck tissue's stiffness × nominal, drawn from ``sc.neck_population`` (a ScenarioCfg).

    The nominal tissue (1000 N/m: 10 mm at 10 N) stands for the mean healthy neck, whose Young's modulus by in-vivo
    ultrasound indentation is 12.8 ± 3.9 kPa (Zheng, Leung & Mak 2000, normal neck tissue); after radiotherapy the
    same study measured 46–108 kPa.  With the stiffness proportional to E at a fixed probe and depth: healthy, a
    normal of mean 1 and sd 3.9 / 12.8 = 0.305 truncated to neck_healthy_range (±2 sd by default, which leaves an
    sd of 0.266); fibrotic,
    U(46 / 12.8, 108 / 12.8) = U(3.6, 8.4) (neck_fibrotic_range); mixed, fibrotic with probability
    neck_fibrotic_fraction.  One scale along any contact normal (axial or on the flank): the study gives one modulus
    per neck, not one per direction.  The muscle's stiffening as it contracts in a head turn (the
    sternocleidomastoid ≈ 23 kPa at rest) is not modelled."""
    k_h, k_f, k_mix = jax.random.split(key, 3)
    lo, hi = sc.neck_healthy_range
    sd = sc.neck_healthy_sd
    healthy = 1.0 + sd * jax.random.truncated_normal(k_h, (lo - 1.0) / sd, (hi - 1.0) / sd, ())
    fibrotic = jax.random.uniform(k_f, (), minval=sc.neck_fibrotic_range[0], maxval=sc.neck_fibrotic_range[1])
    share = {"healthy": 0.0, "stiff_neck": 1.0, "mixed": sc.neck_fibrotic_fraction}[sc.neck_population]
    return jnp.where(jax.random.uniform(k_mix, ()) < share, fibrotic, healthy)


def randomize(key: jax.Array, sc) -> ModelVariation:
    """neck stiffness: from the scenario's population (``neck_stiffness``), the tissue's damping
    scenario.neck_damping × its square root (the damping ratio of the nominal tissue kept: a stiffer spring on the
    same damper would ring); probe mass and inertia: U(0.9, 1.1)×; joint damping: U(0.8, 1.2)×.  The controller
    keeps the nominal model (scene.mx): the mismatch is part of the study."""
    k1, k2, k3 = jax.random.split(key, 3)
    s = neck_stiffness(k1, sc)
    return ModelVariation(neck_stiffness=s,
                          probe_mass=jax.random.uniform(k2, (), minval=0.9, maxval=1.1),
                          joint_damping=jax.random.uniform(k3, (7,), minval=0.8, maxval=1.2),
                          neck_damping=sc.neck_damping * jnp.sqrt(s))


class Batch(NamedTuple):
    """Inputs of a batch of rollouts, stacked on axis 0: scenarios, model variations, sensor-noise keys."""

    scenarios: Scenario
    variations: ModelVariation
    keys: jax.Array


def sample_batch(cfg: Config, geo: Geometry, n: int, seed: int, first: int = 0) -> Batch:
    """Rollouts first..first+n−1 of ``seed``: rollout i draws its scenario, model variation and sensor noise
    from fold_in(PRNGKey(seed), i), so any subset of a batch can be recomputed alone."""
    base = jax.random.PRNGKey(seed)
    keys = jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(first, first + n))
    k_sc, k_model, k_noise = (jax.vmap(lambda k, j=j: jax.random.fold_in(k, j))(keys) for j in range(3))
    scenarios = jax.vmap(lambda k: sample_scenario(k, cfg, geo))(k_sc)
    if cfg.scenario.randomize_model:
        variations = jax.vmap(lambda k: randomize(k, cfg.scenario))(k_model)
    else:
        variations = jax.vmap(lambda _: nominal_variation(cfg.scenario.neck_damping))(k_model)
    return Batch(scenarios=scenarios, variations=variations, keys=k_noise)


DESCRIPTORS = (*(f"{e}{part}" for e in EVENTS for part in ("", "_t0", "_dur", "_mag", "_side")), "path_known_at",
               "neck_stiffness", "neck_damping", "probe_mass", "joint_damping")  # the columns of ``describe``, in order


def describe(sc: Scenario, var: ModelVariation) -> dict:
    """One rollout's scenario as plain values (NumPy, on the host), for the per-rollout tables: for each
    interaction type whether it occurs (``push``: true/false) and, when it does, its onset, duration, magnitude
    and side (``push_t0`` [s], ``push_dur`` [s], ``push_mag`` in the event's unit, ``push_side`` ±1; blank
    otherwise); when the scan path became known [s]; the simulated model's variation (scales of the nominal
    neck stiffness, the tissue's damping [N s/m], probe mass, and each joint's damping as a list)."""
    return describe_batch(jax.tree_util.tree_map(lambda x: np.asarray(x)[None], sc),
                          jax.tree_util.tree_map(lambda x: np.asarray(x)[None], var))[0]


def describe_batch(sc: Scenario, var: ModelVariation) -> list[dict]:
    """``describe`` of every rollout of a batch (leaves with a leading axis of B), one pass per column."""
    r = lambda x: np.round(np.asarray(x, np.float64), 6).tolist()
    cols = {}
    for e in EVENTS:
        ev = sc.events[e]
        on = np.asarray(ev.on).astype(bool).tolist()
        cols[e] = on
        for part, x in (("_t0", ev.t0), ("_dur", ev.dur), ("_mag", ev.mag), ("_side", ev.side)):
            cols[e + part] = [v if o else "" for v, o in zip(r(x), on)]
    cols["path_known_at"] = r(sc.path.known_at)
    cols["neck_stiffness"] = r(var.neck_stiffness)
    cols["neck_damping"] = r(var.neck_damping)
    cols["probe_mass"] = r(var.probe_mass)
    cols["joint_damping"] = r(var.joint_damping)
    n = len(cols["path_known_at"])
    return [{k: v[b] for k, v in cols.items()} for b in range(n)]
