"""The sensing stage: the wrist F/T sensor, the external-torque observer and the camera distances.

State: ``SensingState`` (the F/T low-pass filter, the observer, the camera's delay line).  Inputs per cycle:
the simulator's data after the last step, the arm's kinematics, the humans (``Signals.d``, ``dec``, ``hum``).
Outputs (``Signals.y``, a ``Sensed``): what the
controller may use (filtered F/T wrench, τ_e, camera distances d_h, d_b, d_p) and the truths the metrics use.
``observe`` integrates the observer with the torque applied in the cycle (after the controller).

F/T: MuJoCo's force/torque sensors give the wrench of the flange on the probe in the F/T frame {E} (z along
the probe, into the patient).  With the probe's weight compensated (static model: m g at its centre of mass)
this is the wrench the probe applies to the patient; ᴱf_z > 0 when pressing.  Probe inertia during fast
motion is not compensated, as on the real sensor.  The reading, force and moment, carries Gaussian noise and
goes through the sensor's first-order low-pass (ᴱf_z for a_f); the TCP wrench F_1e that a_n subtracts from τ̂_e
goes through the observer's own lag instead, so that the two agree in a transient and a probe force alone
gives no null-space torque.

τ_e: a generalized-momentum observer (De Luca et al.), r = K_O (M q̇ − ∫ (τ + Cᵀ q̇ − g − B q̇ + r) dt), which
converges to τ_e with time constant 1/K_O; or the simulator's own (constraint + applied forces).  In discrete
time the momentum and the integral are taken at the same instant, the start of cycle k:
r_k = K_O (M_k q̇_k − s_k), then s_k+1 = s_k + dt (τ_k + C_kᵀ q̇_k − g_k − B q̇_k + r_k).  (The momentum of cycle k
against the integral through cycle k would read K_O dt (M q̈) as an external torque: 10 % of the torque that
accelerates the arm at K_O = 100 /s, 1 ms.)

Camera: d_h, d_b and the probe position in the neck frame d_p, sampled at the camera rate with Gaussian
noise, delivered after a latency shorter than one period (both counted in whole control cycles; a latency spike,
faults.cam_late_*, delays a frame by up to CAM_LATE_MAX more), and the newest arrived frame held between
deliveries.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

import numpy as np

from hicjax.core.linalg import fold, mm, safe_norm
from hicjax.core.sections import CAM_LATE_MAX
from hicjax.core.signals import Context, Decoupled, Humans, Kinematics, Sensed, Signals
from hicjax.core.world import Scene
from hicjax.sim import dynamics, faults


class SensingParams(NamedTuple):
    """Traced sensing parameters: observer_gain () [1/s], camera_noise () std [m], ft_noise () force noise std
    [N], ft_torque_noise () moment noise std [N m], ft_cutoff () first-order low-pass cut-off [Hz], f_rate_filter ()
    [s] the time constant of ᴱf_z's filtered derivative."""

    observer_gain: jax.Array
    camera_noise: jax.Array
    ft_noise: jax.Array
    ft_torque_noise: jax.Array
    ft_cutoff: jax.Array
    f_rate_filter: jax.Array


def ft_reading(scene: Scene, sensordata: jax.Array, R_E: jax.Array, probe_mass: float, gravity: jax.Array
               ) -> jax.Array:
    """The probe's wrench on the patient, (6,) in the F/T frame {E}: the force [N] and its moment about the
    sensor's origin [N m], the probe's weight compensated.

    Args:
      sensordata: MJX sensordata.  R_E: (3, 3) orientation of the F/T frame (= TCP frame) in world.
      probe_mass: mass below the sensor used for compensation [kg].  gravity: (3,) [m/s²].
    """
    ids = scene.ids
    f_meas = sensordata[ids.ft_force_adr:ids.ft_force_adr + 3]
    m_meas = sensordata[ids.ft_torque_adr:ids.ft_torque_adr + 3]
    com = scene.mj.body_ipos[ids.probe_body]  # probe centre of mass in {E} [m]
    w_E = mm(R_E.T, probe_mass * gravity)  # weight in {E}
    return jnp.concatenate([f_meas + w_E, m_meas + jnp.cross(com, w_E)])


def tcp_wrench(scene: Scene, R_E: jax.Array, w_E: jax.Array) -> jax.Array:
    """F_1e (6,): the environment's wrench on the robot at the TCP, world frame, force over torque [N, N m] (as
    J1ᵀ F_1e enters τ_e), from the probe's wrench w_E (6,) on the patient in {E} (``ft_reading``)."""
    tcp = scene.mj.site_pos[scene.ids.tcp_site]  # TCP in {E} [m]
    f_env = -w_E[:3]  # the opposite; moved to the TCP: m_tcp = m_site + (o − tcp) × f
    m_env_tcp = -w_E[3:] + jnp.cross(-tcp, f_env)
    return jnp.concatenate([mm(R_E, f_env), mm(R_E, m_env_tcp)])


class ObserverState(NamedTuple):
    """s: (7,) the observer's integral up to the start of the cycle [N m s]; r: (7,) its estimate of τ_e at
    the start of the cycle [N m]."""

    s: jax.Array
    r: jax.Array


def observer_init(dec: Decoupled, qd: jax.Array) -> ObserverState:
    return ObserverState(s=mm(dec.kin.M, qd), r=jnp.zeros_like(qd))


def observer_estimate(obs: ObserverState, kin: Kinematics, qd: jax.Array, gain: jax.Array) -> ObserverState:
    """The estimate at the start of a cycle, r = K_O (M q̇ − s), from the cycle's M (7, 7) and q̇ (7,)."""
    return obs._replace(r=gain * (mm(kin.M, qd) - obs.s))


def observer_integrate(obs: ObserverState, dec: Decoupled, qd: jax.Array, tau: jax.Array, dt: float
                       ) -> ObserverState:
    """The integral through the cycle whose estimate ``obs.r`` is, with the torque τ (7,) applied over it."""
    kin = dec.kin
    return obs._replace(s=obs.s + dt * (tau + mm(dec.C.T, qd) - kin.g - kin.B * qd + obs.r))


class CameraState(NamedTuple):
    """held: (5,) the newest delivered (d_h, d_b, d_p); stamp: () int32 the cycle it was sampled at.  The delay
    line, a ring of the last S sampled frames (frame number mod S): frames (S, 5), sampled (S,) int32 the cycle
    each was sampled at, due (S,) int32 the cycle it is delivered at."""

    held: jax.Array
    stamp: jax.Array
    frames: jax.Array
    sampled: jax.Array
    due: jax.Array


def camera_slots(period_cycles: int, latency_cycles: int, dt: float) -> int:
    """S: enough slots that no frame is overwritten before it is due, even CAM_LATE_MAX late."""
    return (latency_cycles + int(np.ceil(CAM_LATE_MAX / dt))) // period_cycles + 2


def camera_init(true_values: jax.Array, slots: int) -> CameraState:
    """Holding the true values, no frame in the line (sampled −1 is never newer than the held stamp −1)."""
    never = jnp.full((slots,), -1, jnp.int32)
    return CameraState(held=true_values, stamp=jnp.int32(-1), frames=jnp.tile(true_values, (slots, 1)),
                       sampled=never, due=never)


def camera_step(cam: CameraState, true_values: jax.Array, k: jax.Array, key: jax.Array, noise_std: jax.Array,
                period_cycles: int, latency_cycles: int, lost: jax.Array = False, late: jax.Array = 0
                ) -> CameraState:
    """Control cycle k (int32): a frame is sampled every ``period_cycles`` cycles with Gaussian noise, unless
    ``lost`` (a camera outage), and delivered ``latency_cycles`` + ``late`` (a latency spike, int32 cycles ≤
    CAM_LATE_MAX) later, counted in whole cycles (times in seconds carry float32 rounding: compared in seconds, a
    quarter of the frames arrived a cycle late).  The newest frame that has arrived is held; one that arrives
    after a newer one is dropped, as a tracker keeps its latest pose."""
    slot = (k // period_cycles) % cam.due.shape[0]
    sample = ((k % period_cycles) == 0) & ~lost
    noisy = true_values + noise_std * jax.random.normal(jax.random.fold_in(key, k), true_values.shape)
    frames = jnp.where(sample, cam.frames.at[slot].set(noisy), cam.frames)
    sampled = jnp.where(sample, cam.sampled.at[slot].set(k), cam.sampled)
    due = jnp.where(sample, cam.due.at[slot].set(k + latency_cycles + late), cam.due)
    arrived = (due <= k) & (sampled > cam.stamp)
    newest = jnp.argmax(jnp.where(arrived, sampled, -1))
    new = jnp.any(arrived)
    return CameraState(held=jnp.where(new, frames[newest], cam.held), stamp=jnp.where(new, sampled[newest], cam.stamp),
                       frames=frames, sampled=sampled, due=due)


class SensingState(NamedTuple):
    """ft: (6,) the F/T wrench in {E} through the sensor's low-pass [N, N m]; F_n: (6,) the TCP wrench F_1e
    through a low-pass matched to the observer's [N, N m]; qd: (7,) low-pass filtered joint velocity [rad/s];
    obs: the momentum observer; cam: the camera's delay line; ft_held: (6,) the last F/T reading the driver
    delivered, before the low-pass [N, N m] (what a dropout freezes)."""

    ft_held: jax.Array
    f_neck: jax.Array  # () the probe–neck force of the cycle before [N] (its one-cycle step)
    f_z_true: jax.Array  # () the true ᴱf_z of the cycle before [N]
    neck_gap: jax.Array  # () int32 cycles since the neck's force was last above CONTACT_N, all below LOST_N (3: none)
    ft: jax.Array
    f_slow: jax.Array  # () the F/T's ᴱf_z through a further low-pass of time constant f_rate_filter [N]
    F_n: jax.Array
    qd: jax.Array
    obs: ObserverState
    cam: CameraState


CONTACT_N, LOST_N = 5.0, 1.0  # [N] the probe is on the neck above this force, off it below that
DROPOUT_CYCLES = 2  # a contact lost for 1 to this many cycles, then back, is a drop-out


def contact_gap(gap: jax.Array, f_neck: jax.Array) -> tuple[jax.Array, jax.Array]:
    """One cycle of the drop-out counter: ``gap`` () int32 (cycles since the force was last above CONTACT_N, each
    of them below LOST_N; DROPOUT_CYCLES + 1 when none or when one lay between) and this cycle's neck force [N].
    Returns (the new gap, () bool: contact came back after a gap of 1 to DROPOUT_CYCLES cycles)."""
    on, off, never = f_neck > CONTACT_N, f_neck < LOST_N, DROPOUT_CYCLES + 1
    back = on & (gap >= 1) & (gap <= DROPOUT_CYCLES)
    return jnp.where(on, 0, jnp.where(off, jnp.minimum(gap + 1, never), never)).astype(jnp.int32), back


def force_rate(f_slow: jax.Array, f: jax.Array, T: jax.Array, dt: float) -> tuple[jax.Array, jax.Array]:
    """One cycle of the filtered derivative of a force f () [N]: f through a first-order low-pass of time
    constant T [s] (its state f_slow () [N], returned updated) and (f − f_slow)/T [N/s], the derivative through
    the filter 1/(T s + 1); on a ramp it settles at the slope exactly."""
    f_slow = f_slow + dt / (T + dt) * (f - f_slow)
    return f_slow, (f - f_slow) / T


def neck_contact(scene: Scene, d) -> jax.Array:
    """(3,) [N] the probe's force on the neck in the step just taken, world frame: the neck's xfrc_applied, where
    ``physics.advance`` stores it (the tissue's force, ``tissue.force``; the neck is a mocap body, so it moves
    nothing)."""
    return d.xfrc_applied[scene.ids.neck_body, :3]


def probe_torque(kin: Kinematics, geo, w: jax.Array) -> jax.Array:
    """(7,) [N m] the joint torque of a wrench w (6,) [N, N m] on the probe at its centre of mass (MuJoCo's
    xfrc_applied), J1ᵀ of it taken to the TCP: the moment about the TCP is m + (c − p) × f."""
    com = dynamics.probe_point(kin, geo.probe_com)
    return mm(kin.J1.T, jnp.concatenate([w[:3], w[3:] + jnp.cross(com - kin.p, w[:3])]))


def neck_force(scene: Scene, d, z_E: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The probe's force on the neck (``neck_contact``): () its magnitude, normal and friction together, what the
    patient feels [N]; () its component along the probe axis z_E (3,) (world), > 0 pressing [N]."""
    f_c = neck_contact(scene, d)
    return safe_norm(f_c), mm(f_c, z_E)


def camera_truth(kin: Kinematics, hum: Humans, patient_R: jax.Array) -> jax.Array:
    """(5,) the true d_h, d_b and d_p (the probe against the neck where it is) the camera samples."""
    d_h = fold(jnp.minimum, jnp.stack([safe_norm(h - kin.p) for h in hum.hands]))
    d_b = fold(jnp.minimum, jnp.stack([hl.dist for hl in hum.hand_links]))
    d_p = mm(patient_R.T, kin.p - hum.neck_origin)
    return jnp.concatenate([jnp.stack([d_h, d_b]), d_p])


def init(ctx: Context, sp, sig: Signals) -> tuple[SensingState, Signals]:
    """The filters at rest, the observer at the arm's momentum, the camera holding the true distances; the
    measurements before the first cycle (no force, no external torque)."""
    dec, qd = sig.dec, sig.qd
    truth = camera_truth(dec.kin, sig.hum, ctx.patient_R)
    z = jnp.zeros((), qd.dtype)
    state = SensingState(ft_held=jnp.zeros(6), f_neck=z, f_z_true=z, neck_gap=jnp.int32(DROPOUT_CYCLES + 1),
                         ft=jnp.zeros(6), f_slow=z, F_n=jnp.zeros(6), qd=qd, obs=observer_init(dec, qd),
                         cam=camera_init(truth, camera_slots(ctx.rs.camera_period, ctx.rs.camera_latency, ctx.dt)))
    y = Sensed(f_E=jnp.zeros(3), f_rate=z, F_1e=jnp.zeros(6), f_z_true=z, f_neck=z, f_neck_axial=z, dropout=jnp.bool_(False),
               f_neck_step=z, f_z_step=z, tau_e=jnp.zeros(7), tau_e_true=jnp.zeros(7), d_h=truth[0], d_b=truth[1], d_p=truth[2:], qd_f=qd)
    return state, sig._replace(y=y)


def step(ctx: Context, state: SensingState, sp, sig: Signals) -> tuple[SensingState, Signals]:
    """Cycle k at time t [s]: the F/T reading and the simulator's forces are those of the step just taken;
    the rollout's sensor-noise key ``sig.key``; the velocity filter's time constant is
    ``controller.velocity_filter``; ``RolloutSpec.ideal_tau_e``: τ_e from the simulator, not the observer."""
    se, rs, dt, scene, d, kin = sp.sensing, ctx.rs, ctx.dt, ctx.scene, sig.d, sig.dec.kin
    k_ft, k_cam = jax.random.split(jax.random.fold_in(sig.key, sig.k))
    w_E = ft_reading(scene, d.sensordata, kin.R, scene.probe_mass, jnp.asarray(scene.mj.opt.gravity, float))
    noise = jnp.concatenate([se.ft_noise * jax.random.normal(k_ft, (3,)),
                             se.ft_torque_noise * jax.random.normal(jax.random.fold_in(k_ft, 1), (3,))])
    # the sensor's reading, force and moment alike, as its driver delivers it (faults.ft_faulty)
    w_meas = faults.ft_faulty(w_E + noise, state.ft_held, sig.fault, sp.faults.ft_range)
    alpha = dt / (dt + 1.0 / (2 * np.pi * se.ft_cutoff))  # first-order low-pass, as F/T drivers do
    ft = state.ft + alpha * (w_meas - state.ft)
    f_slow, f_rate = force_rate(state.f_slow, ft[2], se.f_rate_filter, dt)
    # a_n compares J1ᵀ F_1e with τ̂_e, which the observer delivers through the first-order lag
    # r_k = r_k−1 + K_O dt (τ_e − r_k−1): the wrench goes through the same lag (none for the ideal τ_e)
    alpha_n = 1.0 if rs.ideal_tau_e else jnp.minimum(se.observer_gain * dt, 1.0)
    F_n = state.F_n + alpha_n * (tcp_wrench(scene, kin.R, w_meas) - state.F_n)
    # external torque of the last step: the joint limits, link pushes, and the wrench on the probe (the humans' and
    # the neck's; J1 of now, 1 ms later)
    tau_e_true = d.qfrc_constraint[:7] + d.qfrc_applied[:7] + probe_torque(kin, ctx.geo, d.xfrc_applied[scene.ids.probe_body])
    qd = sig.qd
    obs = observer_estimate(state.obs, kin, qd, se.observer_gain)
    tau_e = tau_e_true if rs.ideal_tau_e else obs.r
    cam = camera_step(state.cam, camera_truth(kin, sig.hum, ctx.patient_R), sig.k, k_cam, se.camera_noise,
                      rs.camera_period, rs.camera_latency, sig.fault.cam_loss,
                      jnp.where(sig.fault.cam_late, jnp.round(sp.faults.cam_late_extra / dt).astype(jnp.int32), 0))
    d_h = jnp.where(sig.fault.cam_ghost, jnp.minimum(cam.held[0], sp.faults.cam_ghost_distance), cam.held[0])
    T_qd = sp.controller.velocity_filter
    qd_f = jnp.where(T_qd > 0, state.qd + dt / (jnp.maximum(T_qd, 0.0) + dt) * (qd - state.qd), qd)
    f_neck, f_neck_axial = neck_force(scene, d, kin.R[:, 2])
    gap, dropout = contact_gap(state.neck_gap, f_neck)
    y = Sensed(f_E=ft[:3], f_rate=f_rate, F_1e=F_n, f_z_true=w_E[2], f_neck=f_neck, f_neck_axial=f_neck_axial, dropout=dropout,
               f_neck_step=jnp.where(sig.k > 0, jnp.abs(f_neck - state.f_neck), 0.0),
               f_z_step=jnp.where(sig.k > 0, jnp.abs(w_E[2] - state.f_z_true), 0.0), tau_e=tau_e,
               tau_e_true=tau_e_true, d_h=d_h, d_b=cam.held[1], d_p=cam.held[2:], qd_f=qd_f)
    return state._replace(ft_held=w_meas, f_neck=f_neck, f_z_true=w_E[2], neck_gap=gap, ft=ft, f_slow=f_slow, F_n=F_n, qd=qd_f, obs=obs, cam=cam), sig._replace(y=y)


def observe(ctx: Context, state: SensingState, sp, sig: Signals) -> tuple[SensingState, Signals]:
    """The observer's integral through the cycle, after its sent torque was applied (its estimate: ``step``),
    with the joint torque as the robot measures it (``sig.fault.tau_offset``: noise and bias)."""
    tau = sig.sent.tau + sig.fault.tau_offset
    return state._replace(obs=observer_integrate(state.obs, sig.dec, sig.qd, tau, ctx.dt)), sig
