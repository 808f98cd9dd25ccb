"""Two JAX processes on this machine (jax.distributed over localhost, one CPU device each): batch.run_items
shards a batch over both processes' devices, every process gets the whole result, equal to one process's.
The rollout is a stand-in with the rollout function's signature (the plumbing is what is tested here;
tests/test_sharding.py runs real rollouts sharded over two devices of one process)."""

import os
import socket
import subprocess
import sys

import numpy as np

from tests.conftest import child_xla_flags

CHILD = r"""
import sys
import jax
import jax.numpy as jnp
import numpy as np

pid, port, out = int(sys.argv[1]), sys.argv[2], sys.argv[3]
jax.distributed.initialize(coordinator_address=f"localhost:{port}", num_processes=2, process_id=pid)
from hicjax.cycle import batch
from hicjax.sim import scenario

def fake(sp, sc, var, key):  # (params, scenario, variation, key) -> (carry, trajectory)
    x = sp * jnp.arange(5.0) + sc + var + jax.random.uniform(key)
    return None, {"x": x, "s": jnp.sum(x)}

n = 6
sps, sc, var = np.arange(n, dtype=np.float32), np.ones(n, np.float32), np.full(n, 2.0, np.float32)
keys = jax.vmap(jax.random.PRNGKey)(jnp.arange(n))
b = scenario.Batch(scenarios=sc, variations=var, keys=keys)
tr = batch.run_items(fake, sps, b, strategy="vmap")
alone = jax.jit(jax.vmap(lambda *a: fake(*a)[1]))(sps, sc, var, keys)
assert jax.process_count() == 2 and jax.device_count() == 2
np.savez(out, x=tr["x"], s=tr["s"], x1=np.asarray(alone["x"]) if pid == 0 else tr["x"])
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_two_processes_share_a_batch_and_get_the_whole_result(tmp_path):
    port = str(_free_port())
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "XLA_FLAGS": child_xla_flags()}
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(i), port, str(tmp_path / f"p{i}.npz")], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for i in range(2)]
    for p in procs:
        out, _ = p.communicate(timeout=240)
        assert p.returncode == 0, out
    r0, r1 = np.load(tmp_path / "p0.npz"), np.load(tmp_path / "p1.npz")
    assert r0["x"].shape == (6, 5)
    np.testing.assert_array_equal(r0["x"], r1["x"])  # both processes hold the whole batch
    np.testing.assert_array_equal(r0["s"], r1["s"])
    np.testing.assert_allclose(r0["x"], r0["x1"], rtol=1e-6)  # and it is what one unsharded program gives
