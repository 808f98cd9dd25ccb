"""A batch of rollouts sharded over two devices: each item's result does not depend on the device it ran on.

Runs in a subprocess with ``XLA_FLAGS=--xla_force_host_platform_device_count=2`` (two CPU devices; the flag
must be set before JAX starts).  The vmapped mjx.step is slow on a CPU (~100× per environment), so the
rollouts are 4 randomized items of 30 cycles — enough for the sensing noise, the model variation and the
scenario draws to differ per item, which is what a wrong placement would mix up.  The batch runs twice,
the second time with its items permuted so that every item runs on the other device; one compiled program
serves both (a separate one-device program would be a second compile of ~1 min on the CPU)."""

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from tests.conftest import child, child_xla_flags

CHILD = r"""
import json, sys, time
import jax, numpy as np
from hicjax.core import config
from hicjax.cycle import batch, plan, rollout
assert jax.device_count() == 2, jax.devices()
pl = plan.make_plan(config.load(overrides={"scenario.duration": 0.03, "run.stride": 10, "scenario.known_at": [0.0, 0.01]}))
ro = pl.rollout
b = pl.batch(4, 7)
sps = batch.broadcast_params(pl.params, 4)
sharding = batch.batch_sharding()
placed = sorted((d.id, idx[0].start, idx[0].stop) for d, idx in sharding.devices_indices_map((4,)).items())
t0 = time.perf_counter()
perm = np.array([2, 3, 0, 1])  # items 0, 1 move from device 0 to device 1 and back
swapped = jax.tree_util.tree_map(lambda x: x[perm], (sps, b))
a = batch.run_items(ro, sps, b, strategy="vmap")
t1 = time.perf_counter()
p = batch.run_items(ro, swapped[0], swapped[1], strategy="vmap")
print(f"compile and first run {t1 - t0:.1f} s, second run {time.perf_counter() - t1:.1f} s", file=sys.stderr)
json.dump({"placed": placed, "fields": list(rollout.Trajectory._fields),
           "a": [np.asarray(x).tolist() for x in a],
           "p": [np.asarray(x)[np.argsort(perm)].tolist() for x in p]}, sys.stdout)
"""


def start_child():
    """The two-device child (started by conftest at collection, so its compile overlaps the other modules)."""
    out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
    env = {**os.environ, "XLA_FLAGS": child_xla_flags("--xla_force_host_platform_device_count=2"), "JAX_PLATFORMS": "cpu"}
    return subprocess.Popen([sys.executable, "-c", CHILD], env=env, stdout=out, stderr=err), out, err



def test_items_give_the_same_results_on_either_device():
    proc, out_f, err_f = child(__name__, start_child)
    rc = proc.wait(timeout=900)
    out_f.seek(0), err_f.seek(0)
    stdout, stderr = out_f.read().decode(), err_f.read().decode()
    assert rc == 0, stderr[-3000:]
    print(stderr.strip().splitlines()[-1])
    out = json.loads(stdout)
    assert out["placed"] == [[0, 0, 2], [1, 2, 4]], "items 0-1 on device 0, items 2-3 on device 1"
    for name, a, p in zip(out["fields"], out["a"], out["p"]):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(p), err_msg=name)
    f_z = np.asarray(out["a"][out["fields"].index("f_z")])
    assert not np.allclose(f_z[0], f_z[2]), "the items differ (noise, scenario), so a mix-up would show"
