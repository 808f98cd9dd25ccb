
"""The camera's frame timing in whole control cycles, NumPy and JAX alike."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hicjax.sim import sensing

pytestmark = pytest.mark.quick

PERIOD, LATENCY = 33, 20  # cycles: the default 30 Hz camera and 20 ms latency at 1 ms


def _deliveries(k_all, step):
    """The cycles at which a new frame is delivered, and the cycle of the sample each came from."""
    due, delivered_at, sampled_at, last = 0, [], [], None
    for k in k_all:
        sample, due, delivered = step(k, due)
        if sample:
            last = k
        if delivered and (not delivered_at or sampled_at[-1] != last):
            delivered_at.append(int(k))
            sampled_at.append(int(last))
    return np.array(delivered_at), np.array(sampled_at)


def test_every_frame_arrives_exactly_its_latency_after_its_sample():
    """16,000 cycles (485 frames): each frame is delivered exactly LATENCY cycles after it was sampled, with the
    timing evaluated in NumPy (int32) and in JAX.  Compared as float32 seconds (t ≥ t_sample + latency − 1e-9)
    the same schedule delivers 122 of the 485 frames a cycle late in NumPy float32."""
    ks = np.arange(16_000, dtype=np.int32)
    np_step = lambda k, due: sensing.frame_timing(np.int32(k), np.int32(due), PERIOD, LATENCY)
    jax_timing = jax.jit(lambda k, due: sensing.frame_timing(k, due, PERIOD, LATENCY))
    jax_step = lambda k, due: tuple(np.asarray(x) for x in jax_timing(jnp.int32(k), jnp.int32(due)))
    for step in (np_step, jax_step):
        delivered_at, sampled_at = _deliveries(ks, step)
        assert len(delivered_at) == 485
        np.testing.assert_array_equal(delivered_at - sampled_at, LATENCY)
        np.testing.assert_array_equal(sampled_at, np.arange(485) * PERIOD)


def test_camera_step_holds_the_delivered_frame_between_deliveries():
    """The held value changes only at the delivery cycles, to the value sampled LATENCY cycles before."""
    step = jax.jit(lambda cam, v, k: sensing.camera_step(cam, v, k, jax.random.PRNGKey(0), jnp.float32(0.0),
                                                         PERIOD, LATENCY))
    cam = sensing.camera_init(jnp.zeros(5))
    held = []
    for k in range(100):
        cam = step(cam, jnp.full(5, float(k)), jnp.int32(k))
        held.append(float(cam.held[0]))
    held = np.array(held)
    changes = np.flatnonzero(np.diff(held)) + 1
    np.testing.assert_array_equal(changes, [33 + LATENCY, 66 + LATENCY])  # frame 0 (value 0) is already held
    assert held[LATENCY] == 0.0 and held[99] == 66.0
