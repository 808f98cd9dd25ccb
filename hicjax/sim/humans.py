"""The humans stage: the patient's neck and the doctor's hands move along a rollout's scenario, and the forces
they exert on the robot.

State: ``HumansState`` (where the doctor's grasp began).  Inputs per cycle: the scenario, the time, the arm's
kinematics and joint velocity.  Outputs (``Humans``): the patient (neck) frame's origin, both hands, each hand's nearest
link surface, the force on the probe (the patient's push and the doctor's grasp, below the F/T sensor, which
measures them as the real one would), its wrench at the probe's centre of mass, the joint torque of the hands'
contacts with the links, and the grasp and link force magnitudes.

Patient (the neck frame's pose; x along the neck, z up):
  push   the patient pushes the probe back along its axis: a force of `magnitude` N on the probe
         (the F/T sensor feels it as a rise of ᴱf_z, as in the paper's experiment 1).
  sway   lateral sway along y, `magnitude` m amplitude at 0.4 Hz.
  lean   the patient lifts toward the probe: +z by `magnitude` m, slow ramps (40 % of the duration); the
         scan path is in the neck frame, so the robot follows.
  turn   the head turns away: the neck rolls sideways under the probe by `magnitude` m against the neck frame
         (the camera's, to which the scan path is attached; contact is lost), then back.
  sneeze a fast bump +z of `magnitude` m.
Doctor (left hand grasps; right hand approaches or contacts the elbow, link 4):
  grasp    the hand reaches the probe in 0.5 s, holds it through a spring-damper (300 N/m, 20 N s/m) and
           leads it `magnitude` m sideways and back over the duration, then lets go and leaves.
  approach the hand comes within `magnitude` m of the elbow's surface (where the elbow was at home), stays,
           leaves: the arm may avoid it.
  contact  the hand follows the elbow and pushes on it with a force of `magnitude` N along the arm's side
           (force-controlled, as a person presses: ramps of 0.3 s), then leaves.  Any other touch of a hand and
           a link is a penalty spring-damper: the hand's tissue (2000 N/m, 10 N s/m) in series with the doctor's
           arm holding it (300 N/m), so a hand the arm runs into yields as a person's would.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core import linalg
from hicjax.core.profiles import smoothstep
from hicjax.core.signals import Context, HandLink, Humans, Signals
from hicjax.core.world import Event, Geometry, Scenario
from hicjax.sim import dynamics
from hicjax.sim.scenario import ELBOW, lateral
from hicjax.sim.sensing import neck_contact

GRASP_K, GRASP_C = 300.0, 20.0  # hand–probe coupling [N/m], [N s/m]
GRASP_OFFSET = 0.06  # [m] hand centre beside the TCP while holding it (hand radius + half the probe)
GRASP_REACH = 0.5  # [s] to reach the probe or leave it
TISSUE_K, TISSUE_C = 2000.0, 10.0  # the hand's soft tissue against a link [N/m], [N s/m]
ARM_K = 300.0  # [N/m] the doctor's arm holding the hand in place (human hand endpoint stiffness is a few hundred N/m)
CONTACT_K = 1.0 / (1.0 / TISSUE_K + 1.0 / ARM_K)  # [N/m] tissue and arm in series: an unintended touch yields
SWAY_HZ = 0.4
OFF_CYCLES = 20  # the real probe is off the neck after this many cycles without a contact force (MuJoCo's contact
#                  of the scenes before 2026-12-25 flickered to 0 for a cycle or two; the counterfactual rode through)


class HumansState(NamedTuple):
    """anchor: (3,) TCP position when the grasp began; grasped: () whether it has begun.  cf_u: () [m], cf_v: ()
    [m/s]: the tissue's compression and the probe's velocity along the contact normal (toward the arm) of a
    perfectly compliant arm resting on the neck (``compliant_probe``); cf_n: (3,) that normal (world, into the
    neck), the direction of the real probe's last contact force; cf_off: () int32 cycles since the real probe last
    touched the neck."""

    anchor: jax.Array
    grasped: jax.Array
    cf_u: jax.Array
    cf_v: jax.Array
    cf_n: jax.Array
    cf_off: jax.Array


REACH = 0.4  # [m] the doctor's hand comes in toward the arm from this far out on its side


def grasp_nearby(sc: Scenario, t, margin: float) -> jax.Array:
    """() bool: the doctor's hand is on its way to the probe, holding it or leaving it (the grasp's reach, hold
    and leave), or within ``margin`` [s] of that: it passes the arm on the way, which the null-space metrics
    must not count as a null-space event."""
    g = sc.events["grasp"]
    return g.on & (t > g.t0 - margin) & (t < g.t0 + 2 * GRASP_REACH + g.dur + margin)


def scheduled(sc: Scenario, name: str, t) -> jax.Array:
    """() bool: interaction ``name`` is under way at t [s] by the scenario's schedule ([t0, t0 + dur], whatever the
    controller does meanwhile)."""
    ev = sc.events[name]
    return ev.on & (t >= ev.t0) & (t <= ev.t0 + ev.dur)


def window(ev: Event, t, ramp):
    """0 before, 1 inside [t0, t0 + dur] (smooth ramps of ``ramp`` s at each end), 0 after; 0 if off."""
    w = smoothstep((t - ev.t0) / ramp) * smoothstep((ev.t0 + ev.dur - t) / ramp)
    return jnp.where(ev.on, w, 0.0)


def patient_offset(sc: Scenario, t) -> tuple[jax.Array, jax.Array]:
    """(the neck frame's displacement (3,), the neck's displacement (3,)), both in the neck frame [m].  The
    frame — the patient's, to which the scan path is attached — moves with the sway, lean and sneeze; a head
    turn rolls the neck sideways under the probe against that frame (and the camera sees the probe off it)."""
    e = sc.events
    sway = e["sway"].mag * jnp.sin(2 * np.pi * SWAY_HZ * (t - e["sway"].t0)) * window(e["sway"], t, 0.3)
    lean = e["lean"].mag * window(e["lean"], t, 0.4 * e["lean"].dur)
    turn = e["turn"].side * e["turn"].mag * window(e["turn"], t, 0.25)
    sneeze = e["sneeze"].mag * window(e["sneeze"], t, 0.5 * e["sneeze"].dur)
    frame = jnp.array([0.0, sway, lean + sneeze])
    return frame, frame + jnp.array([0.0, turn, 0.0])


def _grasping_hand(sc: Scenario, geo: Geometry, t, tcp, state: HumansState):
    """The left hand: (position (3,), grasp weight w_g () in [0, 1] scaling the coupling, grasp target (3,)
    the TCP is pulled to, new state)."""
    g = sc.events["grasp"]
    park_l = jnp.asarray(geo.park[0])
    t_rel = t - g.t0
    hold_start = GRASP_REACH
    hold = g.on & (t_rel >= hold_start) & (t_rel < hold_start + g.dur)
    start_now = hold & ~state.grasped
    anchor = jnp.where(start_now, tcp, state.anchor)
    grasped = state.grasped | start_now
    beside = jnp.asarray(geo.lateral) * GRASP_OFFSET
    lead = sc.lead_dir * g.mag * jnp.sin(np.pi * jnp.clip((t_rel - hold_start) / g.dur, 0.0, 1.0))
    target = anchor + lead
    reach = smoothstep(t_rel / GRASP_REACH)
    leave = smoothstep((t_rel - hold_start - g.dur) / GRASP_REACH)
    hand_free = jnp.where(t_rel < hold_start, park_l + (tcp + beside - park_l) * reach,
                          target + beside + (park_l - target - beside) * leave)
    left = jnp.where(g.on & (t_rel >= 0), jnp.where(hold, target + beside, hand_free), park_l)
    w_g = jnp.where(hold, smoothstep((t_rel - hold_start) / 0.1), 0.0)  # 0.1 s grip build-up
    return left, w_g, target, state._replace(anchor=anchor, grasped=grasped)


def _arm_hand(sc: Scenario, geo: Geometry, t, kin: dynamics.Kinematics):
    """The right hand: (position (3,), the force it pushes the elbow with (3,) [N], the point it acts at (3,),
    whether it is pushing ()).  It approaches the elbow's home position, or follows the elbow and pushes it
    along the arm's side, coming in from that side."""
    a, c = sc.events["approach"], sc.events["contact"]
    park_r = jnp.asarray(geo.park[1])
    surface = geo.hand_radius + geo.elbow_radius
    home = jnp.asarray(geo.elbow_p)
    near = home + a.side * jnp.asarray(geo.lateral) * (surface + a.mag)
    _, c_loc, _, _, _ = geo.link_geoms[ELBOW]
    elbow = kin.frames_p[ELBOW] + linalg.mm(kin.frames_R[ELBOW], jnp.asarray(c_loc))  # the link4 capsule's centre now
    out = c.side * lateral(elbow)  # from the elbow toward the hand
    w_a, w_c = window(a, t, 0.4), window(c, t, 0.3)
    # the hand comes in from its own side and leaves the same way (from REACH m out along the side's normal),
    # so its path never crosses the arm; parked far away otherwise
    side_a = a.side * jnp.asarray(geo.lateral)
    touch = elbow + out * surface
    hand = jnp.where(w_c > 0, touch + out * REACH * (1.0 - w_c),
                     jnp.where(w_a > 0, near + side_a * REACH * (1.0 - w_a), park_r))
    return hand, -out * (c.mag * w_c), elbow + out * geo.elbow_radius, w_c > 0


def _segment_point(c, axis, half, x):
    """Closest point to x (3,) on the segment c ± half·axis."""
    s = jnp.clip(linalg.mm(x - c, axis), -half, half)
    return c + s * axis


def link_capsules(geo: Geometry, kin: dynamics.Kinematics):
    """Per link capsule, in chain order: (world centre (3,), world axis (3,), half-length [m], radius [m])."""
    return [(kin.frames_p[k] + linalg.mm(kin.frames_R[k], jnp.asarray(c_loc)),
             linalg.mm(kin.frames_R[k], jnp.asarray(a_loc)), float(half), float(rad))
            for k, c_loc, a_loc, half, rad in geo.link_geoms]


def hand_link(geo: Geometry, kin: dynamics.Kinematics, hand: jax.Array) -> HandLink:
    """The least surface distance from a hand sphere to the link capsules, and that link's nearest point."""
    best = None
    for i, (c, ax, half, rad) in enumerate(link_capsules(geo, kin)):  # the first nearest, kept by selects
        pt = _segment_point(c, ax, half, hand)
        vec = hand - pt
        dist = jnp.sqrt(linalg.fold(jnp.add, vec**2) + 1e-12)
        n = vec / dist
        hl = HandLink(dist=dist - rad - geo.hand_radius, link=jnp.int32(i), point=pt + n * rad, normal=n)
        if best is not None:
            nearer = hl.dist < best.dist
            hl = jax.tree_util.tree_map(lambda new, old: jnp.where(nearer, new, old), hl, best)
        best = hl
    return best


def _link_contacts(kin: dynamics.Kinematics, qd: jax.Array, hand_links, push: jax.Array, push_at: jax.Array,
                   touching) -> tuple[jax.Array, jax.Array]:
    """The doctor's push ``push`` (3,) [N] on the elbow at ``push_at`` (3,), and each hand whose ``touching`` flag
    is set against its nearest link, its tissue a penalty spring-damper: (joint torque (7,) [N m], the sum of
    the contact forces [N]).  A pushing hand exerts its push only (its path to the elbow is not a contact)."""
    tau = linalg.mm(dynamics.point_jacobian(kin, push_at, ELBOW).T, push)  # the push acts on the link
    f_link = linalg.safe_norm(push)
    for hl, on in zip(hand_links, touching):
        Jc = dynamics.point_jacobian(kin, hl.point, hl.link)
        pen = jnp.maximum(-hl.dist, 0.0)
        f_mag = jnp.where(on & (pen > 0), jnp.maximum(CONTACT_K * pen + TISSUE_C * linalg.mm(linalg.mm(Jc, qd), hl.normal), 0.0), 0.0)
        tau = tau - linalg.mm(Jc.T, f_mag * hl.normal)
        f_link = f_link + f_mag
    return tau, f_link


def init(ctx: Context, sp, sig: Signals) -> tuple[HumansState, Signals]:
    """Nothing has begun; the humans parked (``parked``)."""
    z = jnp.zeros(())
    return (HumansState(anchor=jnp.zeros(3), grasped=jnp.bool_(False), cf_u=z, cf_v=z, cf_n=sig.dec.kin.R[:, 2],
                        cf_off=jnp.int32(OFF_CYCLES)),
            sig._replace(hum=parked(ctx.geo, sig.dec.kin)))


def step(ctx: Context, state: HumansState, sp, sig: Signals) -> tuple[HumansState, Signals]:
    """The humans of the cycle's scenario and time (``move``), and the compliant counterfactual of the patient's
    motion (``compliant_probe``) with the simulated tissue."""
    state, hum = move(state, sig.sc, ctx.geo, sig.t, sig.dec.kin, sig.qd)
    z_E = sig.dec.kin.R[:, 2]
    # the contact's normal: the direction of the real probe's contact force on the neck in the last step (the probe
    # axis while it scans; sideways when a turning neck meets the probe's flank), kept between contacts
    f_c = neck_contact(ctx.scene, sig.d)
    touching = linalg.mm(f_c, f_c) > 0
    n = jnp.where(touching, f_c / jnp.sqrt(jnp.where(touching, linalg.mm(f_c, f_c), 1.0)), state.cf_n)
    off = jnp.where(touching, 0, jnp.minimum(state.cf_off + 1, OFF_CYCLES))
    state = state._replace(cf_n=n, cf_off=off)
    v_in = -linalg.mm(linalg.mm(ctx.patient_R, hum.neck_v), n)  # the neck's velocity into the probe [m/s]
    state, f_n = compliant_probe(state, v_in, axis_mass(sig.dec, n), sig.model.tissue.k, sig.model.tissue.c, ctx.dt,
                                 off < OFF_CYCLES)
    # along the contact's normal, the direction the neck's force is split along (rollout.neck_force_causes)
    return state, sig._replace(hum=hum._replace(f_patient=f_n, n_neck=n))


def axis_mass(dec: dynamics.Decoupled, axis: jax.Array) -> jax.Array:
    """[kg] the arm's apparent mass at the TCP along a unit axis (3,) with every other direction free,
    1 / (aᵀ J_v M⁻¹ J_vᵀ a): the inertia a perfectly compliant arm still opposes to a push along it."""
    Jz = linalg.mm(dec.kin.J1[:3].T, axis)
    return 1.0 / jnp.maximum(linalg.mm(Jz, linalg.cho_solve(dec.M_chol, Jz[:, None])[:, 0]), 1e-9)


def compliant_probe(state: HumansState, v_in: jax.Array, m: jax.Array, k: jax.Array, c: jax.Array, dt: float,
                    on: jax.Array = True) -> tuple[HumansState, jax.Array]:
    """One step of a perfectly compliant arm (no stiffness, no damping; its apparent mass m [kg] along the contact
    normal) resting on the neck's tissue (k [N/m], c [N s/m]) whose surface moves into the probe at v_in [m/s]:
    the tissue's compression u and the probe's velocity v, semi-implicit Euler.  Returns (state, the tissue's
    force on it [N] ≥ 0): what the patient's motion alone would press the neck with, which a real arm's
    impedance adds to.  Left behind by a neck that moves away (u < 0), the probe is taken to rest on it again
    (u = 0, v = v_in): the counterfactual carries no force without the patient's motion into it.  While the real
    probe is off the neck (``on`` false: no contact force for OFF_CYCLES), the compliant one is off it too — no
    force, at rest where the arm is (u = 0, v = 0) — so that a neck coming back meets it at the neck's own speed
    and the probe's approach stays the controller's, and a neck the real probe has left cannot press it."""
    f = jnp.maximum(k * state.cf_u + c * (v_in - state.cf_v), 0.0) * (state.cf_u > 0) * on
    v = state.cf_v + dt * f / m
    u = state.cf_u + dt * (v_in - v)
    rest = u <= 0
    u_new = jnp.where(rest, 0.0, u)
    v_new = jnp.where(rest, v_in, v)
    return state._replace(cf_u=jnp.where(on, u_new, 0.0), cf_v=jnp.where(on, v_new, 0.0)), f


def move(state: HumansState, sc: Scenario, geo: Geometry, t, kin: dynamics.Kinematics, qd: jax.Array
         ) -> tuple[HumansState, Humans]:
    """The humans at time t [s] against the arm's current kinematics and joint velocity qd (7,)."""
    patient_R = jnp.asarray(geo.patient_R, float)
    (frame, neck_q), (_, neck_v) = jax.jvp(lambda s: patient_offset(sc, s), (t,), (jnp.ones_like(t),))
    patient_p = jnp.asarray(geo.patient_p, float) + linalg.mm(patient_R, frame)
    left, w_g, grasp_target, state = _grasping_hand(sc, geo, t, kin.p, state)
    right, push, push_at, pushing = _arm_hand(sc, geo, t, kin)
    hands = (left, right)
    hand_links = tuple(hand_link(geo, kin, h) for h in hands)
    tau_link, f_link = _link_contacts(kin, qd, hand_links, push, push_at, (jnp.bool_(True), ~pushing))
    push = sc.events["push"]
    f_push = push.mag * window(push, t, 0.15) * (-kin.R[:, 2])  # back along the probe axis
    f_grasp = w_g * (GRASP_K * (grasp_target - kin.p) - GRASP_C * linalg.mm(kin.J1[:3], qd))
    f_probe = f_push + f_grasp
    com = dynamics.probe_point(kin, geo.probe_com)
    xfrc = jnp.concatenate([f_probe, jnp.cross(kin.p - com, f_probe)])  # at the TCP, as MuJoCo wants it at the COM
    neck_origin = jnp.asarray(geo.patient_p, float) + linalg.mm(patient_R, neck_q)
    return state, Humans(patient_p=patient_p, neck_q=neck_q, neck_v=neck_v, neck_origin=neck_origin,
                         hands=hands, hand_links=hand_links, f_probe=f_probe, f_push=f_push, xfrc=xfrc, tau_link=tau_link,
                         f_grasp=linalg.safe_norm(f_grasp), f_link=f_link, side=avoid_side(kin, hands),
                         f_patient=jnp.zeros(()), n_neck=kin.R[:, 2])


def parked(geo: Geometry, kin: dynamics.Kinematics) -> Humans:
    """The humans before anything happens: the neck at rest, both hands parked, no forces."""
    hands = (jnp.asarray(geo.park[0]), jnp.asarray(geo.park[1]))
    z3, z = jnp.zeros(3), jnp.zeros(())
    return Humans(patient_p=jnp.asarray(geo.patient_p, float), neck_q=z3, neck_v=z3,
                  neck_origin=jnp.asarray(geo.patient_p, float), hands=hands,
                  hand_links=tuple(hand_link(geo, kin, h) for h in hands), f_probe=z3, f_push=z3, xfrc=jnp.zeros(6),
                  tau_link=jnp.zeros(7), f_grasp=z, f_link=z, side=avoid_side(kin, hands), f_patient=z,
                  n_neck=kin.R[:, 2])


def avoid_side(kin: dynamics.Kinematics, hands) -> jax.Array:
    """Sign of Δ that turns joint 1 away from the nearer hand: away from the side of the arm's vertical
    plane the hand is on (a hand on the arm's right, −lateral, gives Δ > 0 as in the paper)."""
    elbow = kin.frames_p[ELBOW]
    d = [linalg.safe_norm(h - elbow) for h in hands]
    h = jnp.where(d[0] < d[1], hands[0], hands[1])
    return jnp.where(linalg.mm(h - elbow, lateral(elbow)) > 0, -1.0, 1.0)
