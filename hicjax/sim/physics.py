"""The physics stage: the simulated world (MJX) — the arm under the commanded torque and the neck's tissue
(``tissue``), the mocap bodies of the patient, the neck and the doctor's hands — advanced by one ``mjx.step``.

State: ``mjx.Data``.  Two calls per cycle: ``read`` at its start gives the arm's joint state and its decoupled
dynamics (``Signals.q``, ``qd``, ``dec``); ``step`` applies the sent torque and the humans' poses and forces and
advances the simulator (``Signals.d_next``, the mocap positions applied, recorded for replays, and MuJoCo Warp's
overflow flag of the step, ``Signals.overflow``).  The
simulated world is the nominal model with the rollout's ``ModelVariation`` applied and its neck's tissue
(``simulated_model``); the controller keeps the nominal model.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core import linalg
from hicjax.core.signals import Context, Humans, Kinematics, Signals
from hicjax.core.world import Geometry, ModelVariation, Scene
from hicjax.sim import dynamics, tissue
from hicjax.sim.scene import N_ARM, init_data, is_warp, jax_model, mjx, overflow


class SimModel(NamedTuple):
    """The simulated world of a rollout: mx, the mjx.Model with the rollout's variation; tissue, its neck's."""

    mx: mjx.Model
    tissue: tissue.Tissue


def simulated_model(scene: Scene, var: ModelVariation) -> SimModel:
    """The simulated world: the nominal model with the variation's fields scaled, and the constants MuJoCo
    derives from the masses at qpos0 (``mj_setConst``) that the constraint solver reads made anew for the arm
    (``arm_invweights``): the joint limits' regularization uses dof_invweight0 (body_invweight0 a contact's, which
    the scene has none of), and a heavier probe changes both; the neck's tissue at the rollout's stiffness (``tissue.tissue``)."""
    ids = scene.ids
    arm = np.array(ids.arm_dof)

    def varied(mx):
        return mx.replace(
            dof_damping=mx.dof_damping.at[arm].multiply(var.joint_damping),
            body_mass=mx.body_mass.at[ids.probe_body].multiply(var.probe_mass),
            body_inertia=mx.body_inertia.at[ids.probe_body].multiply(var.probe_mass),
        )

    mx = varied(scene.mx)
    # the weights come from MJX's JAX kinematics, also when the physics runs on MuJoCo Warp
    bodies = np.array(arm_bodies(scene))
    body_w, dof_w = arm_invweights(varied(jax_model(scene)) if is_warp(scene) else mx, bodies, arm)
    return SimModel(mx=mx.replace(body_invweight0=mx.body_invweight0.at[bodies].set(body_w),
                                  dof_invweight0=mx.dof_invweight0.at[arm].set(dof_w)),
                    tissue=tissue.tissue(var.neck_stiffness, var.neck_damping))


def arm_bodies(scene: Scene) -> tuple[int, ...]:
    """The bodies the arm's joints move: link1..link7 and the probe."""
    return (*scene.ids.link_bodies, scene.ids.probe_body)


def arm_invweights(mx, bodies: np.ndarray, dofs: np.ndarray) -> tuple[jax.Array, jax.Array]:
    """MuJoCo's inverse weights at qpos0 (as mj_setConst defines them): per body (len(bodies), 2) the mean of
    the diagonals of J M⁻¹ Jᵀ for the translational and rotational Jacobians of its centre of mass, per dof
    (len(dofs),) the diagonal of M⁻¹ (tests/test_scene.py checks both against native mj_setConst)."""
    d = mjx.make_data(mx)
    d = mjx.com_pos(mx, mjx.kinematics(mx, d))
    d = mjx.crb(mx, d)
    Minv = jnp.linalg.inv(mjx.full_m(mx, d))
    rows = []
    for b in bodies:
        jacp, jacr = mjx.jac(mx, d, d.xipos[b], b)  # (nv, 3) each
        rows.append(jnp.stack([jnp.trace(jacp.T @ Minv @ jacp), jnp.trace(jacr.T @ Minv @ jacr)]) / 3.0)
    return jnp.stack(rows), jnp.diagonal(Minv)[dofs]


def init(ctx: Context, sp, sig: Signals) -> tuple[mjx.Data, Signals]:
    """The arm at home, at rest, the patient at its place; the signals of ``read``."""
    d = init_data(ctx.scene)
    d = d.replace(mocap_pos=d.mocap_pos.at[ctx.scene.ids.patient_mocap].set(jnp.asarray(ctx.geo.patient_p,
                                                                                        d.qpos.dtype)))
    return read(ctx, d, sp, sig)


def read(ctx: Context, d: mjx.Data, sp, sig: Signals) -> tuple[mjx.Data, Signals]:
    """The cycle's start: the arm's q, q̇ (7,) and the decoupled dynamics at them, from the simulator's data."""
    q, qd = d.qpos[:7], d.qvel[:7]
    return d, sig._replace(d=d, q=q, qd=qd, dec=dynamics.decouple(ctx.scene, q, qd))


def step(ctx: Context, d: mjx.Data, sp, sig: Signals) -> tuple[mjx.Data, Signals]:
    """The simulator's step with the sent torque, the humans and the neck's tissue (``advance``) in the simulated
    world."""
    d, mocap_pos = advance(ctx.scene, ctx.geo, sig.model, d, sig.sent.tau, sig.hum, sig.dec.kin, sig.qd)
    return d, sig._replace(d_next=d, mocap_pos=mocap_pos, overflow=overflow(ctx.scene, d))


def probe_neck(geo: Geometry, kin: Kinematics, qd: jax.Array, hum: Humans, ts: tissue.Tissue
               ) -> tuple[tissue.Contact, jax.Array]:
    """The probe–neck contact at the arm's kinematics ``kin`` and joint velocity qd (7,), the neck where the humans
    put it (``hum.neck_origin``, moving at ``hum.neck_v`` in the patient frame): (the contact, (3,) [N] the probe's
    force on the neck, world, ``tissue.force``)."""
    R_n = jnp.asarray(geo.patient_R, float)  # the neck's orientation, the patient's
    tip = tuple(dynamics.probe_point(kin, e) for e in geo.tip_ends)
    neck = tuple(hum.neck_origin + linalg.mm(R_n, jnp.asarray(e, float)) for e in geo.neck_ends)
    ct = tissue.capsules(tip, geo.tip_radius, neck, geo.neck_radius)
    v_rel = linalg.mm(dynamics.point_jacobian(kin, ct.point, N_ARM), qd) - linalg.mm(R_n, hum.neck_v)
    return ct, tissue.force(ct, v_rel, ts)


def advance(scene: Scene, geo: Geometry, sim: SimModel, d: mjx.Data, tau: jax.Array, hum: Humans,
            kin: Kinematics, qd: jax.Array) -> tuple[mjx.Data, jax.Array]:
    """One simulator step with the torque τ (7,) [N m], the humans' mocap poses and forces and the neck's tissue
    applied; ``kin`` and qd (7,) are the arm's state at the step's start.  The neck (a mocap body) goes where the
    humans put it; the tissue's force of that state (``probe_neck``) acts on the probe at the contact's point,
    beside the humans' wrench, and its reaction is stored as the neck's xfrc_applied (the neck, a mocap body, is
    not moved by it): the force on the neck in the step just taken, which the next cycle reads
    (``sensing.neck_contact``).  Returns (next data, the mocap positions applied (nmocap, 3))."""
    ids = scene.ids
    ct, f_neck = probe_neck(geo, kin, qd, hum, sim.tissue)
    com = dynamics.probe_point(kin, geo.probe_com)
    xfrc_probe = hum.xfrc + jnp.concatenate([-f_neck, jnp.cross(ct.point - com, -f_neck)])
    quat = jnp.asarray(geo.patient_quat, float)
    mocap_pos = d.mocap_pos.at[ids.patient_mocap].set(hum.patient_p).at[ids.neck_mocap].set(hum.neck_origin)
    mocap_pos = mocap_pos.at[ids.hand_mocap[0]].set(hum.hands[0]).at[ids.hand_mocap[1]].set(hum.hands[1])
    mocap_quat = d.mocap_quat.at[ids.patient_mocap].set(quat).at[ids.neck_mocap].set(quat)
    xfrc = d.xfrc_applied.at[ids.probe_body].set(xfrc_probe).at[ids.neck_body].set(
        jnp.concatenate([f_neck, jnp.zeros(3, f_neck.dtype)]))
    d = d.replace(ctrl=tau, mocap_pos=mocap_pos, mocap_quat=mocap_quat,
                  qfrc_applied=d.qfrc_applied.at[:7].set(hum.tau_link), xfrc_applied=xfrc)
    return mjx.step(sim.mx, d), mocap_pos
