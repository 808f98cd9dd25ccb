"""The physics stage: the simulated world (MJX) — the arm under the commanded torque, the neck's tissue,
the mocap bodies of the patient and the doctor's hands — advanced by one ``mjx.step``.

State: ``mjx.Data``.  Two calls per cycle: ``read`` at its start gives the arm's joint state and its decoupled
dynamics (``Signals.q``, ``qd``, ``dec``); ``step`` applies the sent torque and the humans' poses and forces and
advances the simulator (``Signals.d_next``, the mocap positions applied, recorded for replays, and MuJoCo Warp's
overflow flag of the step, ``Signals.overflow``).  The
simulated model is the nominal one with the rollout's ``ModelVariation`` applied (``simulated_model``); the
controller keeps the nominal one.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core.signals import Context, Humans, Signals
from hicjax.core.world import Geometry, ModelVariation, Scene
from hicjax.sim import dynamics
from hicjax.sim.scene import init_data, is_warp, jax_model, mjx, overflow


def simulated_model(scene: Scene, var: ModelVariation):
    """The simulated mjx.Model: the nominal one with the variation's fields scaled, and the constants MuJoCo
    derives from the masses at qpos0 (``mj_setConst``) that the constraint solver reads made anew for the arm
    (``arm_invweights``): the contact rows' regularization uses body_invweight0, the joint limits'
    dof_invweight0, and a heavier probe changes both."""
    ids = scene.ids
    tissue = np.array(ids.tissue_joints)
    tissue_dofs = np.array(scene.mj.jnt_dofadr[tissue])
    arm = np.array(ids.arm_dof)

    def varied(mx):  # the tissue's damping scales with √k: its damping ratio stays the nominal tissue's
        return mx.replace(
            jnt_stiffness=mx.jnt_stiffness.at[tissue].multiply(var.neck_stiffness),
            dof_damping=mx.dof_damping.at[tissue_dofs].multiply(jnp.sqrt(var.neck_stiffness)).at[arm].multiply(
                var.joint_damping),
            body_mass=mx.body_mass.at[ids.probe_body].multiply(var.probe_mass),
            body_inertia=mx.body_inertia.at[ids.probe_body].multiply(var.probe_mass),
        )

    mx = varied(scene.mx)
    # the weights come from MJX's JAX kinematics, also when the physics runs on MuJoCo Warp
    bodies = np.array(arm_bodies(scene))
    body_w, dof_w = arm_invweights(varied(jax_model(scene)) if is_warp(scene) else mx, bodies, arm)
    return mx.replace(body_invweight0=mx.body_invweight0.at[bodies].set(body_w),
                      dof_invweight0=mx.dof_invweight0.at[arm].set(dof_w))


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
    """The simulator's step with the sent torque and the humans (``advance``) in the simulated model."""
    d, mocap_pos = advance(ctx.scene, ctx.geo, sig.model, d, sig.sent.tau, sig.hum)
    return d, sig._replace(d_next=d, mocap_pos=mocap_pos, overflow=overflow(ctx.scene, d))


def advance(scene: Scene, geo: Geometry, mx_sim, d: mjx.Data, tau: jax.Array, hum: Humans
            ) -> tuple[mjx.Data, jax.Array]:
    """One simulator step with the torque τ (7,) [N m] and the humans' mocap poses and forces applied; the
    neck's driven joints get the patient's displacement and its rate (MJX does not move a mocap body's children).
    Returns (next data, the mocap positions applied (nmocap, 3))."""
    ids = scene.ids
    drive_q, drive_v = np.array(ids.patient_qpos), np.array(ids.patient_dof)
    mocap_pos = d.mocap_pos.at[ids.patient_mocap].set(hum.patient_p)
    mocap_pos = mocap_pos.at[ids.hand_mocap[0]].set(hum.hands[0]).at[ids.hand_mocap[1]].set(hum.hands[1])
    mocap_quat = d.mocap_quat.at[ids.patient_mocap].set(jnp.asarray(geo.patient_quat, float))
    d = d.replace(ctrl=tau, mocap_pos=mocap_pos, mocap_quat=mocap_quat, qpos=d.qpos.at[drive_q].set(hum.neck_q),
                  qvel=d.qvel.at[drive_v].set(hum.neck_v),
                  qfrc_applied=d.qfrc_applied.at[:7].set(hum.tau_link),
                  xfrc_applied=d.xfrc_applied.at[ids.probe_body].set(hum.xfrc))
    return mjx.step(mx_sim, d), mocap_pos
