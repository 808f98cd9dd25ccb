"""A batch of rollouts sharded over two devices gives the results of one device.

Runs in a subprocess with ``XLA_FLAGS=--xla_force_host_platform_device_count=2`` (two CPU devices; the flag
must be set before JAX starts).  The vmapped mjx.step is slow on a CPU (~100× per environment), so the
rollouts are 4 randomized items of 30 cycles — enough for the sensing noise, the model variation and the
scenario draws to differ per item, which is what a wrong placement would mix up."""

import json
import os
import subprocess
import sys

import numpy as np

CHILD = r"""
import json, sys
import jax, numpy as np
from hicjax import config, rollout
from hicjax.scene import load_scene
assert jax.device_count() == 2, jax.devices()
cfg = config.load(overrides={"scenario.duration": 0.03, "run.stride": 10, "scenario.known_at": [0.0, 0.01]})
scene = load_scene()
geo, ro = rollout.for_spec(scene, rollout.spec(cfg))
b = rollout.make_batch(cfg, geo, 4, 7)
sps = rollout.broadcast_params(config.study_params(cfg, tuple(scene.mj.jnt_range[0])), 4)
args = jax.device_put((sps, b.scenarios, b.variations, b.keys), rollout.batch_sharding())
out = rollout.jitted(ro, "vmap")(*args)
both = sorted({d.id for d in out.f_z.sharding.device_set})
two = rollout.run_items(ro, sps, b, strategy="vmap")
one = rollout.run_items(ro, sps, b, strategy="vmap", devices=jax.devices()[:1])
json.dump({"devices": both, "fields": list(rollout.Trajectory._fields),
           "two": [np.asarray(x).tolist() for x in two], "one": [np.asarray(x).tolist() for x in one]}, sys.stdout)
"""


def test_two_devices_give_the_one_device_results():
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2", "JAX_PLATFORMS": "cpu"}
    res = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    out = json.loads(res.stdout)
    assert out["devices"] == [0, 1], "the item axis is split over both devices"
    for name, two, one in zip(out["fields"], out["two"], out["one"]):
        np.testing.assert_array_equal(np.asarray(two), np.asarray(one), err_msg=name)
    f_z = np.asarray(out["two"][out["fields"].index("f_z")])
    assert not np.allclose(f_z[0], f_z[1]), "the items differ (noise, scenario), so a mix-up would show"
