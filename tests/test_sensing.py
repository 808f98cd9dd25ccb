
"""The camera's delay line in whole control cycles: every frame's latency, the held frame, latency spikes."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hicjax.sim import sensing

pytestmark = pytest.mark.quick

PERIOD, LATENCY = 33, 20  # cycles: the default 30 Hz camera and 20 ms latency at 1 ms
SLOTS = sensing.camera_slots(PERIOD, LATENCY, 1e-3)


def _held(n: int, lost=None, late=None) -> tuple[np.ndarray, np.ndarray]:
    """(held value, held stamp) (n,) of a camera whose true value at cycle k is k (noise-free), run for n
    cycles in one compiled scan; ``lost``, ``late`` (n,) the outage flags and extra latency [cycles]."""
    lost = np.zeros(n, bool) if lost is None else lost
    late = np.zeros(n, np.int32) if late is None else late

    def body(cam, x):
        k, lo, la = x
        cam = sensing.camera_step(cam, jnp.full(5, k, jnp.float32), k, jax.random.PRNGKey(0), jnp.float32(0.0),
                                  PERIOD, LATENCY, lo, la)
        return cam, (cam.held[0], cam.stamp)

    ks = jnp.arange(n, dtype=jnp.int32)
    _, (held, stamp) = jax.jit(lambda xs: jax.lax.scan(body, sensing.camera_init(jnp.full(5, -1.0), SLOTS), xs))(
        (ks, jnp.asarray(lost), jnp.asarray(late, jnp.int32)))
    return np.asarray(held), np.asarray(stamp)


def test_every_frame_arrives_exactly_its_latency_after_its_sample():
    """16,000 cycles (485 frames): the held value changes exactly at each frame's sample + LATENCY, to the value
    sampled then (counted in int32 cycles; compared as float32 seconds, t ≥ t_sample + latency − 1e-9, the same
    schedule delivered 122 of the 485 frames a cycle late)."""
    held, stamp = _held(16_000)
    changes = np.flatnonzero(np.diff(held)) + 1
    np.testing.assert_array_equal(changes, np.arange(485) * PERIOD + LATENCY)
    np.testing.assert_array_equal(held[changes], np.arange(485) * PERIOD)
    np.testing.assert_array_equal(stamp[changes], held[changes])
    assert np.all(held[:LATENCY] == -1.0)  # the initial truth until the first frame arrives


def test_camera_step_holds_the_delivered_frame_between_deliveries():
    """The held value changes only at the delivery cycles, to the value sampled LATENCY cycles before."""
    held, _ = _held(100)
    changes = np.flatnonzero(np.diff(held)) + 1
    np.testing.assert_array_equal(changes, [LATENCY, 33 + LATENCY, 66 + LATENCY])
    assert held[LATENCY] == 0.0 and held[99] == 66.0


def test_a_latency_spike_delays_its_frames_and_a_newer_frame_supersedes_them():
    """Frames sampled in a spike of 100 extra cycles (cycles 60–140: the frames of 66, 99, 132) are due 120
    cycles after their sample (186, 219, 252); the frame of 165 arrives on time at 185, newer than every late
    one, so those are dropped when they come: the frame of 33 is held from 53 to 185."""
    late = np.where((np.arange(400) >= 60) & (np.arange(400) < 140), 100, 0).astype(np.int32)
    held, stamp = _held(400, late=late)
    changes = np.flatnonzero(np.diff(held)) + 1
    np.testing.assert_array_equal(changes, [20, 53, 185, 218, 251, 284, 317, 350, 383])
    np.testing.assert_array_equal(held[changes], [0, 33, 165, 198, 231, 264, 297, 330, 363])
    assert np.all(stamp[185:218] == 165)  # the late frames of 66 (186) and 99 (219) never replace it
    assert np.all(held[53:185] == 33.0)


def test_slots_hold_the_longest_spike():
    """No frame is overwritten before it is due: S periods exceed the latency plus CAM_LATE_MAX."""
    assert SLOTS * PERIOD > LATENCY + sensing.CAM_LATE_MAX / 1e-3
    late = np.full(2000, int(sensing.CAM_LATE_MAX / 1e-3), np.int32)
    held, _ = _held(2000, late=late)
    changes = np.flatnonzero(np.diff(held)) + 1
    np.testing.assert_array_equal(changes - held[changes], LATENCY + 500)  # every frame, 520 cycles late


def test_the_drop_out_counter_counts_contact_lost_for_one_or_two_cycles():
    """sensing.contact_gap on a constructed neck-force sequence [N]: contact (> 5 N) lost below 1 N for one cycle
    and for two cycles, then back, is a drop-out each; three cycles off, a gap through 3 N (a soft landing, not a
    separation) and the first touch are not."""
    from hicjax.sim.sensing import contact_gap

    f = [0, 0, 12, 12, 0, 11.5, 12, 0, 0, 12, 12, 0, 0, 0, 12, 12, 3, 0, 12, 12]
    gap, backs = jnp.int32(3), []
    for x in f:
        gap, back = contact_gap(gap, jnp.float32(x))
        backs.append(bool(back))
    assert [i for i, b in enumerate(backs) if b] == [5, 9], "after one cycle off and after two; not after three"


def test_the_force_rate_settles_at_a_ramps_slope_and_lags_a_sine_as_its_filter_does():
    """ᴱḟ_z's filtered derivative (factors.f_lead's input): on a 40 N/s ramp it settles at 40 N/s; on a 5 Hz
    sine of amplitude A its steady amplitude and phase are those of s/(T s + 1): ωA/√(1 + (ωT)²), lead
    90° − atan(ωT) (within the backward Euler's error at 1 ms)."""
    dt, T = 1e-3, 0.01
    t = np.arange(4000) * dt

    def run(f):
        def body(fs, x):
            fs, rate = sensing.force_rate(fs, x, jnp.float32(T), dt)
            return fs, rate
        return np.asarray(jax.lax.scan(body, jnp.float32(f[0]), jnp.asarray(f, jnp.float32))[1])

    assert run(3.0 + 40.0 * t)[-1] == pytest.approx(40.0, rel=1e-3)
    w, A = 2 * np.pi * 5.0, 2.0
    rate = run(A * np.sin(w * t))[2000:]
    ref = A * w / np.sqrt(1 + (w * T) ** 2) * np.cos(w * t[2000:] - np.arctan(w * T))
    assert np.max(np.abs(rate - ref)) < 0.03 * A * w
