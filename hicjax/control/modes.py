"""Algorithm 1: mode selection, the desired values of each mode, min-jerk recovery and task progress t_p.

The modes stage: state ``ModeState``.  Inputs per cycle: the factors, the TCP pose and q1, the neck frame, the
time, the side away from the doctor.  Outputs: the mode (in the state) and the desired values ``Desired``,
blended over ``handover_time`` after a mode change (``handover``).

Modes (paper Tab. "Mode Design"):
  WAITING    no trajectory yet: hold the pose at the moment of entering.
  SCANNING   follow the scanning trajectory x_d(t_p); t_p advances.
  RECOVERY   min-jerk from the pose at entry to x_d(t_p), tracking form; x2d ← q1 every 100 cycles (by default it
             lands at a bounded speed, ``approach``, and restarts from the TCP's pose when pushed off, ``replan``).
  GUIDING    a hand holds the probe: x1d = x1, x2d = x2 (the robot is soft and follows).
  AVOIDING   as scanning, and x2d += a_b Δ per cycle away from the doctor; back when the doctor leaves.
  CONTACTING as scanning (the null-space stiffness drops through a_n).

Interpretations beyond the paper's text (docs/design.md §4):
  * t_p advances by dt in every mode that runs the main task (scanning, avoiding, contacting); the listing's
    ``t_p += dt`` after ``break`` never runs.
  * ‖x̃‖ in the mode test is the TCP position error to x_d(t_p) [m] (position and rotation have no common
    unit); x_d(t_p) is interpolated linearly between the trajectory's points rather than rounded to one.
  * The trajectory, the recovery start and target are kept in the neck frame, so they follow the patient.
  * Outside avoiding the x2d offset returns toward 0 at most at x2d_return ("incrementally"); with a handover
    time, recovery and guiding leave it where their q1 set-point is, so scanning resumes from there.
  * After t_p reaches T the scan holds its last point.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.core import profiles, so3
from hicjax.core.linalg import mm, safe_norm
from hicjax.core.signals import Context, Desired, Factors, Signals
from hicjax.core.world import ScanPath
from hicjax.control.factors import Thresholds

WAITING, SCANNING, RECOVERY, GUIDING, AVOIDING, CONTACTING = range(6)
MODE_NAMES = ("waiting", "scanning", "recovery", "guiding", "avoiding", "contacting")
X2D_UPDATE_CYCLES = 100  # recovery: x2d ← q1 every 100 control cycles (paper)


class ModeParams(NamedTuple):
    """Traced parameters of the modes.  delta [rad/cycle], T_rec [s], q1_min/q1_max [rad] (avoiding limits),
    x2d_return [rad/s]: rate at which x2d's offset returns to the scan's q1 outside avoiding,
    handover_time [s]: desired values blend from the old mode's to the new mode's over this time after a mode
    change (0: they switch at once, as the paper's Algorithm 1 does).  or_grouped: () 1 → the task test reads
    A∧(B∨C), 0 → (A∧B)∨C (``select``).  approach_speed [m/s]: recovery descends the last stretch onto the neck
    along the probe axis at this peak speed, from approach_clearance [m] above the surface (``approach``; 0: one
    min-jerk straight to the path point, as before); its first stretch lasts at most T_rec at the peak speed
    recovery_speed [m/s] (``approach``).  replan_error [m]: a recovery whose TCP has left its path by more than this
    restarts from the TCP's pose (0: never).  descent_gate: () 1 → a recovery begun off the neck rises to its
    hover point and its descent waits there until a_p > a_pt (the camera sees the probe over the neck), 0 → it
    keeps a low start's height and does not wait."""

    delta: jax.Array
    T_rec: jax.Array
    q1_min: jax.Array
    q1_max: jax.Array
    handover_time: jax.Array
    or_grouped: jax.Array
    x2d_return: jax.Array
    approach_speed: jax.Array
    approach_clearance: jax.Array
    recovery_speed: jax.Array
    replan_error: jax.Array
    descent_gate: jax.Array


class ModeState(NamedTuple):
    """Carried from cycle to cycle.

    Attributes:
      mode: () int32.  t_p: () task progress [s].  cycle: () int32 cycles in the current mode.
      hold_p (3,), hold_R (3, 3), hold_q1 (): waiting pose (world).
      rec_t: () time in recovery [s].  rec_p0 (3,), rec_R0 (3, 3): recovery start pose (neck frame).
      rec_lift: () bool, the recovery began with the camera seeing the probe off the neck (a_p ≤ a_pt) and the
        descent gate on: it rises to its hover height even from below it (``approach``'s keep_low off).
      x2d_rec: () recovery's q1 set-point.  x2d_offset: () avoiding offset [rad].
      ho_t: () time since the last mode change [s].  ho_p (3,), ho_R (3, 3), ho_q1 (), ho_v (6,), ho_a (6,):
      the desired values handed over at that change.  last_p, last_R, last_q1, last_v, last_a: those of the last
      cycle.
    """

    mode: jax.Array
    t_p: jax.Array
    cycle: jax.Array
    hold_p: jax.Array
    hold_R: jax.Array
    hold_q1: jax.Array
    rec_t: jax.Array
    rec_p0: jax.Array
    rec_R0: jax.Array
    rec_lift: jax.Array
    x2d_rec: jax.Array
    x2d_offset: jax.Array
    ho_t: jax.Array
    ho_p: jax.Array
    ho_R: jax.Array
    ho_q1: jax.Array
    ho_v: jax.Array
    ho_a: jax.Array
    last_p: jax.Array
    last_R: jax.Array
    last_q1: jax.Array
    last_v: jax.Array
    last_a: jax.Array


def init_state(p: jax.Array, R: jax.Array, q1: jax.Array) -> ModeState:
    """Waiting at the current pose (p (3,), R (3, 3), q1 ())."""
    z, z6 = jnp.zeros((), p.dtype), jnp.zeros(6, p.dtype)
    return ModeState(mode=jnp.int32(WAITING), t_p=z, cycle=jnp.int32(0), hold_p=p, hold_R=R, hold_q1=q1,
                     rec_t=z, rec_p0=jnp.zeros(3, p.dtype), rec_R0=jnp.eye(3, dtype=p.dtype), rec_lift=jnp.bool_(False),
                     x2d_rec=q1,
                     x2d_offset=z, ho_t=z, ho_p=p, ho_R=R, ho_q1=q1, ho_v=z6, ho_a=z6, last_p=p, last_R=R,
                     last_q1=q1, last_v=z6, last_a=z6)


def select(f: Factors, th: Thresholds, err: jax.Array, has_traj: jax.Array, recovering=False, or_grouped=0.0
           ) -> jax.Array:
    """Algorithm 1's mode (int32) from the factors, the position error ‖x̃‖ [m] to x_d(t_p) and whether a
    trajectory is known.  Precedence: guiding, waiting, then the task test, contacting, avoiding, scanning,
    else recovery.  The listing's task test ``(‖x̃‖<ε)&&(a_p>a_pt)||(a_f>a_ft)`` = A && B || C reads
    (A∧B)∨C with C's operator precedence (or_grouped = 0: on track near the neck, or pressing), A∧(B∨C)
    grouped (or_grouped = 1: on track, and near the neck or pressing).  ``recovering``: a recovery whose
    min-jerk has not ended yet, which the task modes do not interrupt (their desired pose x_d(t_p) would jump
    ahead of the min-jerk's: up to ε = 2 cm, a 30 N, 9 N m step at the default stiffness, measured)."""
    A, B, C = err < th.eps, f.a_p > th.a_pt, f.a_f > th.a_ft
    test = jnp.where(jnp.asarray(or_grouped) > 0.5, A & (B | C), (A & B) | C)
    on_task = test & ~jnp.asarray(recovering)
    near = f.a_b > th.a_bt
    task_mode = jnp.where(near & (f.a_n > th.a_nt), CONTACTING, jnp.where(near, AVOIDING, SCANNING))
    mode = jnp.where(on_task, task_mode, RECOVERY)
    mode = jnp.where(has_traj, mode, WAITING)
    return jnp.where(f.a_h >= th.a_ht, GUIDING, mode).astype(jnp.int32)


def path_point(path: ScanPath, t_p: jax.Array) -> jax.Array:
    """x_d(t_p) (3,) in the neck frame, linear between the N points spread over [0, T]."""
    n = path.p.shape[0]
    u = jnp.clip(t_p / path.T, 0.0, 1.0) * (n - 1)
    i = jnp.clip(jnp.floor(u), 0, n - 2).astype(jnp.int32)
    w = u - i
    return (1.0 - w) * path.p[i] + w * path.p[i + 1]


def min_jerk(p0, R0, p1, R1, t, T):
    """Min-jerk from (p0, R0) to (p1, R1) over T [s], at time t (clipped to [0, T]).

    Position p0 + (p1 − p0) s(u), orientation R0 Exp(s(u) Log(R0ᵀ R1)) (on SO(3)), s = ``profiles.min_jerk``,
    u = t / T.  Returns (p (3,), R (3, 3), v (6,), a (6,)) with v, a = linear over angular, in the frame of
    p0, R0.
    """
    s, sd, sdd = profiles.min_jerk_timed(t, T)
    phi = so3.log(mm(R0.T, R1))  # body-frame rotation vector
    dp = p1 - p0
    omega_dir = mm(R0, phi)  # ω = R0 φ ṡ (R0 Exp(sφ) φ = R0 φ)
    v = jnp.concatenate([dp * sd, omega_dir * sd])
    a = jnp.concatenate([dp * sdd, omega_dir * sdd])
    return p0 + dp * s, mm(R0, so3.exp(s * phi)), v, a


DESCENT_MIN_S = 0.2  # [s] the shortest descent: its acceleration 5.77 h / T² fed forward stays small for a short h


def descent_time(h: jax.Array, v_app: jax.Array) -> jax.Array:
    """[s] a min-jerk descent of h [m] whose peak speed is v_app [m/s], 1.875 |h| / v_app, and at least
    DESCENT_MIN_S (over 1.3 mm at 4 cm/s the min-jerk would take 60 ms, and its acceleration fed forward through Λ1
    stepped the command by 2 N m in a cycle, measured); 0 when v_app is 0."""
    return jnp.where(v_app > 0, jnp.maximum(1.875 * jnp.abs(h) / jnp.where(v_app > 0, v_app, 1.0), DESCENT_MIN_S), 0.0)


def approach(p0, R0, p1, R1, n, hover, v_app, t, T_max, v_free, keep_low=True):
    """Recovery's path when it lands on the neck at a bounded speed, in the neck frame: from (p0, R0) a min-jerk to
    the point above the path point p1 at the height h_H = min(h0, hover) along the outward normal n (3,)
    (h0 = (p0 − p1)·n; a start already below the hover height keeps its height, so a probe in contact is not
    lifted; keep_low () False: h_H = hover, a probe off the neck rises out of the space the neck may come back
    to), turning to R1, over T_A = 1.875 max(d / v_free, θ / (10 v_free)) (the min-jerk's peak speed v_free
    [m/s], d its distance [m], θ its rotation [rad] at 10 v_free rad/s), between DESCENT_MIN_S and T_max [s]; then
    a min-jerk descent along −n onto p1 whose peak speed is v_app [m/s] (``descent_time``).  A real ultrasound
    robot meets the skin at a few cm/s: the descent crosses the surface, which lies ``ScanPath.depth`` above p1,
    at ≈ 0.8 v_app.  Returns (p (3,), R (3, 3), v (6,), a (6,), the recovery's duration T_A + T_B [s], the first
    stretch's T_A [s])."""
    d = p0 - p1
    h0 = mm(d, n)
    tan0 = d - h0 * n  # the offset across the normal, removed in the first stretch
    h_H = jnp.where(keep_low, jnp.minimum(h0, hover), hover)
    phi = so3.log(mm(R0.T, R1))
    reach = jnp.maximum(safe_norm(tan0 + (h0 - h_H) * n), 0.1 * safe_norm(phi))  # [m], rotation at 10 v_free rad/s
    T_A = jnp.clip(1.875 * reach / v_free, DESCENT_MIN_S, T_max)
    T_B = descent_time(h_H, v_app)
    sA, vA, aA = profiles.min_jerk_timed(t, T_A)
    sB, vB, aB = profiles.min_jerk_timed(t - T_A, jnp.maximum(T_B, 1e-6))
    lin = lambda dA, dB: -tan0 * dA + n * ((h_H - h0) * dA - h_H * dB)
    w = mm(R0, phi)
    p = p1 + tan0 * (1.0 - sA) + n * (h0 + (h_H - h0) * sA - h_H * sB)
    return (p, mm(R0, so3.exp(sA * phi)), jnp.concatenate([lin(vA, vB), w * vA]),
            jnp.concatenate([lin(aA, aB), w * aA]), T_A + T_B, T_A)


def recovery_path(state: ModeState, mp: ModeParams, path: ScanPath, target_n: jax.Array, rec_t: jax.Array):
    """Recovery's desired (p, R, v, a) in the neck frame at time rec_t [s] since it started from state.rec_p0, rec_R0,
    its duration [s] and when its descent begins [s]: ``approach`` when approach_speed > 0, else one min-jerk over
    T_rec to the path point (no descent: T_rec)."""
    n = -path.R[:, 2]  # outward: against the probe axis at the path
    new = approach(state.rec_p0, state.rec_R0, target_n, path.R, n, path.depth + mp.approach_clearance,
                   mp.approach_speed, rec_t, mp.T_rec, mp.recovery_speed, ~state.rec_lift)
    old = (*min_jerk(state.rec_p0, state.rec_R0, target_n, path.R, rec_t, mp.T_rec), mp.T_rec, mp.T_rec)
    return jax.tree_util.tree_map(lambda a, b: jnp.where(mp.approach_speed > 0, a, b), new, old)


def handover(state: ModeState, entered: jax.Array, des: Desired, T_h: jax.Array, dt: float
             ) -> tuple[ModeState, Desired]:
    """Blends the desired values from those handed over at the last mode change to the current mode's ``des``
    over T_h [s] along a min-jerk profile s, so neither the spring forces K x̃ nor the feed-forward terms
    (Λ1 ẍ1d + μ11 ẋ1d + D1 ẋ1d) jump at a change: the pose and q1 move from the old rest point to the new one,
    the twist and acceleration fed forward fade from the old mode's to the new mode's, (1 − s) v_old + s v_new.
    (Guiding entered in the middle of a recovery would otherwise drop recovery's D1 ẋ1d, up to 5 N at its peak
    velocity, in one cycle.)  The blend moves the springs' rest points; it is not a motion to track.
    T_h ≤ 0: ``des`` unchanged (the paper's switch)."""
    ho_t = jnp.where(entered, 0.0, state.ho_t + dt)
    ho_p, ho_R, ho_q1, ho_v, ho_a = (jnp.where(entered, last, held) for last, held in (
        (state.last_p, state.ho_p), (state.last_R, state.ho_R), (state.last_q1, state.ho_q1),
        (state.last_v, state.ho_v), (state.last_a, state.ho_a)))
    T = jnp.where(T_h > 0, T_h, 1.0)
    s = profiles.min_jerk(ho_t / T)
    blend = Desired(p=ho_p + s * (des.p - ho_p), R=mm(ho_R, so3.exp(s * so3.log(mm(ho_R.T, des.R)))),
                    v=ho_v + s * (des.v - ho_v), a=ho_a + s * (des.a - ho_a), q1=ho_q1 + s * (des.q1 - ho_q1))
    out = jax.tree_util.tree_map(lambda b, d: jnp.where(T_h > 0, b, d), blend, des)
    return state._replace(ho_t=ho_t, ho_p=ho_p, ho_R=ho_R, ho_q1=ho_q1, ho_v=ho_v, ho_a=ho_a, last_p=out.p,
                          last_R=out.R, last_q1=out.q1, last_v=out.v, last_a=out.a), out


def _x2d(state: ModeState, mode, cycle, f: Factors, mp: ModeParams, path: ScanPath, q1, side, dt):
    """(recovery's q1 set-point, the offset of x2d from the scan's q1).  Recovery takes x2d ← q1 on entry and
    every 100 cycles (the paper); with a handover time it follows q1 continuously instead, on the same time scale
    (a step of K2 (q1 − x2d) every 100 ms would step the torque).  Avoiding moves the offset by a_b Δ per cycle
    away from the doctor, inside the joint limits; the other task modes return it toward 0 at x2d_return.  With a
    handover time, the offset also holds where recovery's and guiding's q1 set-points are, so that the task
    modes resume from there ("incrementally") instead of pulling q1 back to the scan's in one handover: recovery
    lets q1 drift up to 0.5 rad, and a 0.1 s handover of that (K2 = 50 N m/rad) drained the tank by 1.5 J in
    5 ms (measured)."""
    periodic = (cycle % X2D_UPDATE_CYCLES == 0) & ((cycle == 0) | (mp.handover_time <= 0))
    follow = jnp.where(mp.handover_time > 0, state.x2d_rec + (q1 - state.x2d_rec) / X2D_UPDATE_CYCLES, state.x2d_rec)
    x2d_rec = jnp.where(mode == RECOVERY, jnp.where(periodic, q1, follow), state.x2d_rec)
    off = state.x2d_offset
    off_avoid = jnp.clip(off + f.a_b * mp.delta * side, mp.q1_min - path.q1, mp.q1_max - path.q1)
    step = mp.x2d_return * dt
    off_back = off - jnp.clip(off, -step, step)
    held = jnp.where(mode == RECOVERY, x2d_rec, q1) - path.q1
    task = jnp.where(mode == AVOIDING, off_avoid, off_back)
    return x2d_rec, jnp.where(((mode == RECOVERY) | (mode == GUIDING)) & (mp.handover_time > 0), held, task)


def init(ctx: Context, sp, sig: Signals) -> tuple[ModeState, Signals]:
    """Waiting at the arm's pose before the first cycle."""
    kin = sig.dec.kin
    state = init_state(kin.p, kin.R, sig.q[0])
    return state, sig._replace(mode=state.mode)


def step(ctx: Context, state: ModeState, sp, sig: Signals) -> tuple[ModeState, Signals]:
    """Algorithm 1 on the cycle's factors (``advance``): the mode, whether it changed, the desired values."""
    kin, hum = sig.dec.kin, sig.hum
    new, des = advance(state, sig.fa, sp.thresholds, sp.modes, sig.sc.path, p=kin.p, R=kin.R, q1=sig.q[0],
                       patient_p=hum.patient_p, patient_R=ctx.patient_R, t=sig.t,
                       side=hum.side, dt=ctx.dt)
    return new, sig._replace(mode=new.mode, mode_changed=(new.mode != state.mode) & (sig.k > 0), des=des)


def _recovery_clock(state: ModeState, f: Factors, th: Thresholds, mp: ModeParams, mode, start_rec, T_hover, dt):
    """(recovery's time rec_t [s], rec_lift) of the cycle.  A recovery begun off the neck (``ModeState.rec_lift``)
    waits at the hover point, at the end of its first stretch T_hover [s] (where the min-jerk's velocity and
    acceleration fed forward vanish) and never within the descent, while the camera does not see the probe over
    the neck (a turned head): the neck coming back would otherwise strike a probe already inside the space it
    returns to."""
    rec_lift = jnp.where(start_rec, (mp.descent_gate > 0) & (f.a_p <= th.a_pt), state.rec_lift)
    hover = (rec_lift & (mp.approach_speed > 0) & (mode == RECOVERY) & (state.rec_t < T_hover)
             & (state.rec_t + dt >= T_hover) & (f.a_p <= th.a_pt))
    return jnp.where(start_rec, 0.0, jnp.where(hover, state.rec_t, state.rec_t + dt)), rec_lift


def advance(state: ModeState, f: Factors, th: Thresholds, mp: ModeParams, path: ScanPath, *, p, R, q1,
            patient_p, patient_R, t, side, dt) -> tuple[ModeState, Desired]:
    """One control cycle of Algorithm 1.

    Args:
      state: the mode state.  f: factors.  th: thresholds.  mp: mode parameters.  path: the scan.
      p (3,), R (3, 3), q1 (): current TCP pose (world) and joint-1 angle.
      patient_p (3,), patient_R (3, 3): the patient (neck) frame in world.  t: () time [s].
      side: () ±1, the sign of Δ that moves the arm away from the nearest hand.  dt: control period [s].
    Returns:
      (new state, desired values; v and a are nonzero only in recovery, which uses the tracking form).
    """
    to_world = lambda x: patient_p + mm(patient_R, x)
    target_n = path_point(path, state.t_p)  # x_d(t_p), neck frame
    target_R_n = path.R
    err = safe_norm(p - to_world(target_n))
    # a recovery whose TCP a push has carried off its path restarts from the TCP's pose: the spring would otherwise
    # store the displacement while a_f keeps it soft and release it when the push ends (the path's own point, not
    # the handover's blend toward it, which a restart sends back to its start)
    on_path, _, _, _, T_total, T_hover = recovery_path(state, mp, path, target_n, state.rec_t + dt)
    replan = (state.mode == RECOVERY) & (mp.replan_error > 0) & (safe_norm(p - to_world(on_path)) > mp.replan_error)
    recovering = (state.mode == RECOVERY) & ((state.rec_t + dt < T_total) | replan)
    mode = select(f, th, err, t >= path.known_at, recovering, mp.or_grouped)
    entered = mode != state.mode

    hold_p = jnp.where(entered & (mode == WAITING), p, state.hold_p)
    hold_R = jnp.where(entered & (mode == WAITING), R, state.hold_R)
    hold_q1 = jnp.where(entered & (mode == WAITING), q1, state.hold_q1)
    cycle = jnp.where(entered, 0, state.cycle + 1)

    start_rec = (entered | replan) & (mode == RECOVERY)
    rec_t, rec_lift = _recovery_clock(state, f, th, mp, mode, start_rec, T_hover, dt)
    rec_p0 = jnp.where(start_rec, mm(patient_R.T, p - patient_p), state.rec_p0)
    rec_R0 = jnp.where(start_rec, mm(patient_R.T, R), state.rec_R0)
    x2d_rec, x2d_offset = _x2d(state, mode, cycle, f, mp, path, q1, side, dt)

    main_task = (mode == SCANNING) | (mode == AVOIDING) | (mode == CONTACTING)
    t_p = jnp.where(main_task, jnp.minimum(state.t_p + dt, path.T), state.t_p)

    # desired values of each mode
    rp, rR, rv, ra, _, _ = recovery_path(state._replace(rec_p0=rec_p0, rec_R0=rec_R0, rec_lift=rec_lift), mp, path,
                                         target_n, rec_t)
    zero6 = jnp.zeros(6, p.dtype)
    task = (to_world(target_n), mm(patient_R, target_R_n), zero6, zero6, path.q1 + x2d_offset)
    options = {
        WAITING: (hold_p, hold_R, zero6, zero6, hold_q1),
        SCANNING: task,
        RECOVERY: (to_world(rp), mm(patient_R, rR), jnp.concatenate([mm(patient_R, rv[:3]), mm(patient_R, rv[3:])]),
                   jnp.concatenate([mm(patient_R, ra[:3]), mm(patient_R, ra[3:])]), x2d_rec),
        GUIDING: (p, R, zero6, zero6, q1),
        AVOIDING: task,
        CONTACTING: task,
    }
    des = Desired(*[jax.lax.select_n(mode, *[options[m][k] for m in range(6)]) for k in range(5)])
    new = state._replace(mode=mode, t_p=t_p, cycle=cycle, hold_p=hold_p, hold_R=hold_R, hold_q1=hold_q1,
                         rec_t=rec_t, rec_p0=rec_p0, rec_R0=rec_R0, rec_lift=rec_lift, x2d_rec=x2d_rec,
                         x2d_offset=x2d_offset)
    return handover(new, entered | start_rec, des, mp.handover_time, dt)
