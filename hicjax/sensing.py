"""Sensing models: the wrist F/T sensor, the external-torque observer and the camera distances.

F/T: MuJoCo's force/torque sensors give the wrench of the flange on the probe in the F/T frame {E} (z along
the probe, into the patient).  With the probe's weight compensated (static model: m g at its centre of mass)
this is the wrench the probe applies to the patient; ᴱf_z > 0 when pressing.  Probe inertia during fast
motion is not compensated, as on the real sensor.

τ_e: a generalized-momentum observer (De Luca et al.), r = K_O (M q̇ − ∫ (τ + Cᵀ q̇ − g − B q̇ + r) dt), which
converges to τ_e with time constant 1/K_O; or the simulator's own (constraint + applied forces).

Camera: d_h, d_b and the probe position in the neck frame d_p, sampled at the camera rate with Gaussian
noise, delivered after a latency shorter than one period, and held between samples.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from hicjax.dynamics import Decoupled
from hicjax.scene import Scene


def ft_wrench(scene: Scene, sensordata: jax.Array, R_E: jax.Array, probe_mass: float, gravity: jax.Array):
    """The probe's wrench on the patient.

    Args:
      sensordata: MJX sensordata.  R_E: (3, 3) orientation of the F/T frame (= TCP frame) in world.
      probe_mass: mass below the sensor used for compensation [kg].  gravity: (3,) [m/s²].
    Returns:
      (f_E (3,) force in {E} [N], F_1e (6,) the external wrench on the robot at the TCP, world frame,
      force over torque [N, N m], as J1ᵀ F_1e enters τ_e).
    """
    ids = scene.ids
    f_meas = sensordata[ids.ft_force_adr:ids.ft_force_adr + 3]
    m_meas = sensordata[ids.ft_torque_adr:ids.ft_torque_adr + 3]
    com = scene.mj.body_ipos[ids.probe_body]  # probe centre of mass in {E} [m]
    tcp = scene.mj.site_pos[ids.tcp_site]  # TCP in {E} [m]
    w_E = R_E.T @ (probe_mass * gravity)  # weight in {E}
    f_E = f_meas + w_E  # force the probe applies to the patient
    m_E = m_meas + jnp.cross(com, w_E)  # its moment about the sensor origin
    # the environment's wrench on the robot is the opposite; moved to the TCP: m_tcp = m_site + (o − tcp) × f
    f_env = -f_E
    m_env_tcp = -m_E + jnp.cross(-tcp, f_env)
    return f_E, jnp.concatenate([R_E @ f_env, R_E @ m_env_tcp])


class ObserverState(NamedTuple):
    """s: (7,) the observer's integral [N m s]; r: (7,) its estimate of τ_e [N m]."""

    s: jax.Array
    r: jax.Array


def observer_init(dec: Decoupled, qd: jax.Array) -> ObserverState:
    return ObserverState(s=dec.kin.M @ qd, r=jnp.zeros_like(qd))


def observer_step(obs: ObserverState, dec: Decoupled, qd: jax.Array, tau: jax.Array, gain: jax.Array,
                  dt: float) -> ObserverState:
    """One cycle with the torque τ (7,) applied over the last period."""
    kin = dec.kin
    s = obs.s + dt * (tau + dec.C.T @ qd - kin.g - kin.B * qd + obs.r)
    return ObserverState(s=s, r=gain * (kin.M @ qd - s))


class CameraState(NamedTuple):
    """held: (5,) delivered (d_h, d_b, d_p); pending: (5,) sampled, not yet delivered; due: () its time [s]."""

    held: jax.Array
    pending: jax.Array
    due: jax.Array


def camera_init(true_values: jax.Array) -> CameraState:
    return CameraState(held=true_values, pending=true_values, due=jnp.zeros((), true_values.dtype))


def camera_step(cam: CameraState, true_values: jax.Array, k: jax.Array, t: jax.Array, key: jax.Array,
                noise_std: jax.Array, period_cycles: int, latency: float) -> CameraState:
    """Control cycle k at time t: sample every ``period_cycles`` cycles, deliver ``latency`` s later."""
    sample = (k % period_cycles) == 0
    noisy = true_values + noise_std * jax.random.normal(jax.random.fold_in(key, k), true_values.shape)
    pending = jnp.where(sample, noisy, cam.pending)
    due = jnp.where(sample, t + latency, cam.due)
    held = jnp.where(t >= due - 1e-9, pending, cam.held)
    return CameraState(held=held, pending=pending, due=due)
