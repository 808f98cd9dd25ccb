"""Batch execution: many rollouts of one compiled rollout function, on whatever devices there are.

``run_items`` runs item i = (params[i], batch[i]) for every i: "vmap" compiles one batched program whose item
axis is sharded over all devices (those of every process under ``jax.distributed``) with ``jax.sharding`` —
the way on GPUs; "loop" compiles one unbatched rollout and dispatches it per item from a thread per CPU core —
the fastest on CPUs, where a vmapped mjx.step runs ~100× slower per environment (docs/performance.md);
"auto" picks by backend.  Compiled forms are cached per rollout function, so every batch, run and sweep of
one RolloutSpec in a process shares one compile.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core.helpers import Counter
from hicjax.core.world import BATCH_AXIS
from hicjax.sim.scenario import Batch

STRATEGIES = ("auto", "vmap", "loop")


def take(batch: Batch, i: int) -> tuple:
    """(scenario, variation, key) of rollout i of the batch."""
    return jax.tree_util.tree_map(lambda x: x[i], (batch.scenarios, batch.variations, batch.keys))


def broadcast_params(sp, n: int):
    """The same parameter pytree for n items (a leading axis of size n on every leaf)."""
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n, *jnp.shape(x))), sp)


_JITTED: dict = {}  # (id(rollout), strategy) -> (rollout, jitted): the rollout is kept so its id stays unique


def jitted(rollout: Callable, strategy: str) -> Callable:
    """The jitted form of a rollout function: "vmap" takes (params, scenarios, variations, keys) with a leading
    item axis on each, "loop" one item.  Both return the Trajectory only."""
    key = (id(rollout), strategy)
    if key not in _JITTED:
        f = lambda sp, sc, var, k: rollout(sp, sc, var, k)[1]
        _JITTED[key] = (rollout, jax.jit(jax.vmap(f, axis_name=BATCH_AXIS) if strategy == "vmap" else f))
    return _JITTED[key][1]


def resolve_strategy(strategy: str) -> str:
    if strategy == "auto":
        return "loop" if jax.default_backend() == "cpu" else "vmap"
    if strategy not in STRATEGIES:
        raise ValueError(f"unknown strategy {strategy!r}; use one of {list(STRATEGIES)}")
    return strategy


def batch_sharding(devices=None):
    """A NamedSharding that splits axis 0 over ``devices`` (default: all local and remote JAX devices)."""
    devices = list(devices) if devices is not None else jax.devices()
    mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))


def to_host(x: jax.Array) -> np.ndarray:
    """The whole of a (possibly sharded) array as NumPy, on every process: with several processes
    (``jax.distributed``), each holds only its devices' shards and they are gathered first."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)


COMPILE_S: dict = {}  # (id(rollout), strategy, shapes) -> seconds its program took to compile (or load from cache)
_COMPILED: dict = {}  # the same key -> (rollout, compiled program); the rollout is kept so its id stays unique
_TRACED: dict = {}  # the same key -> (rollout, its trace): traced ahead of its compile (``vmapped_out_info``)
TRACE_AHEAD_S: dict = {}  # the same key -> seconds that trace took (a part of COMPILE_S spent before the compile)


def _key(rollout, strategy: str, args) -> tuple:
    leaves = jax.tree_util.tree_leaves(args)
    return (id(rollout), strategy, jax.tree_util.tree_structure(args), tuple((x.shape, str(x.dtype)) for x in leaves))


def compiled(rollout, strategy: str, args):
    """The jitted form of ``rollout`` (``jitted``) compiled ahead of time for these arguments (padded and sharded,
    vmapped; one item, looped) once, so its compile time is measured apart from its runs (COMPILE_S, with the
    trace that ``vmapped_out_info`` made of it, if any)."""
    key = _key(rollout, strategy, args)
    if key not in _COMPILED:
        t0 = time.perf_counter()
        _, traced = _TRACED.pop(key, (None, None))
        lowered = traced.lower() if traced is not None else jitted(rollout, strategy).lower(*args)
        _COMPILED[key] = (rollout, lowered.compile())
        COMPILE_S[key] = TRACE_AHEAD_S.get(key, 0.0) + time.perf_counter() - t0
    return _COMPILED[key][1]


def padded_size(n: int, pad_to: int | None, devices) -> int:
    """The item axis of a vmapped call of n items: at least pad_to, a multiple of the devices' number."""
    size = max(n, pad_to or 0)
    return size + (-size) % len(devices)


def _abstract(item: tuple, size: int, sharding=None):
    """``size`` items shaped as ``item``, as ShapeDtypeStructs (placed by ``sharding``)."""
    return jax.tree_util.tree_map(lambda x: jax.ShapeDtypeStruct((size, *np.shape(x)), np.asarray(x).dtype,
                                                                 sharding=sharding), item)


def vmapped_out_info(rollout, item: tuple, size: int, devices) -> object:
    """The Trajectory's shapes (ShapeDtypeStructs, leading axis ``size``) of the vmapped program for ``size`` items
    shaped as ``item`` (params, scenario, variation, key of one rollout), sharded over ``devices`` as
    ``dispatch_vmap`` places them: traced once, and that trace kept for the program's compile (``compiled``), so
    sizing a chunk by its record costs no trace of its own."""
    args = _abstract(item, size, batch_sharding(devices))
    key = _key(rollout, "vmap", args)
    if key in _COMPILED:
        return _COMPILED[key][1].out_info
    if key not in _TRACED:
        t0 = time.perf_counter()
        _TRACED[key] = (rollout, jitted(rollout, "vmap").trace(*args))
        TRACE_AHEAD_S[key] = time.perf_counter() - t0
    return _TRACED[key][1].out_info


def drop_trace(rollout, item: tuple, size: int) -> None:
    """Forgets a trace ``vmapped_out_info`` made that no compile will use (a chunk sized again)."""
    key = _key(rollout, "vmap", _abstract(item, size))
    _TRACED.pop(key, None)
    TRACE_AHEAD_S.pop(key, None)


def dispatch_vmap(rollout, args, n, devices, pad_to):
    """Starts the batched program on the devices: the Trajectory as (padded, sharded) device arrays, its first
    n items the batch's.  On a GPU the call returns only once XLA's while loop has ended (it reads the loop's
    condition on the host), so a caller that overlaps host work runs it from a thread (``sweep``)."""
    size = padded_size(n, pad_to, devices)  # the sharded axis divides evenly
    args = jax.tree_util.tree_map(
        lambda x: np.concatenate([np.asarray(x), np.repeat(np.asarray(x)[-1:], size - n, 0)]), args)
    args = jax.device_put(args, batch_sharding(devices))
    return compiled(rollout, "vmap", args)(*args)


def _run_loop(rollout, args, n, devices, counter: Counter):
    item = lambda i: jax.device_put(jax.tree_util.tree_map(lambda x: x[i], args), devices[i % len(devices)])
    # one device: compiled ahead of time (timed in COMPILE_S); several (forced host devices) compile per device
    f = compiled(rollout, "loop", item(0)) if len(devices) == 1 else jitted(rollout, "loop")
    results: list = [None] * n

    def one(i):
        results[i] = jax.tree_util.tree_map(np.asarray, f(*item(i)))
        counter.add()

    one(0)  # compiles, when not yet, before the threads start
    with ThreadPoolExecutor(max_workers=max(1, min(os.cpu_count() or 1, n - 1))) as pool:
        list(pool.map(one, range(1, n)))
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *results)


def run_items(rollout: Callable, sps, batch: Batch, *, strategy: str = "auto",
              progress: Callable[[int, int], None] | None = None, devices=None, pad_to: int | None = None):
    """Runs item i = (sps[i], batch[i]) for every i and stacks the Trajectories on axis 0 (NumPy arrays);
    every process gets the whole result.  ``strategy``: see the module docstring.  ``devices``: default all.
    pad_to: (vmap) pad the item axis to this size so batches of varying size share one compile."""
    return start_items(rollout, sps, batch, strategy=strategy, progress=progress, devices=devices, pad_to=pad_to)()


def start_items(rollout: Callable, sps, batch: Batch, *, strategy: str = "auto",
                progress: Callable[[int, int], None] | None = None, devices=None, pad_to: int | None = None
                ) -> Callable:
    """``run_items`` in two halves: starts the work and returns a function that waits for it and returns the
    stacked Trajectories.  With "vmap" the devices compute while the caller goes on; "loop" runs at once."""
    n = batch.keys.shape[0]
    strategy = resolve_strategy(strategy)
    devices = list(devices) if devices is not None else jax.devices()
    args = (sps, batch.scenarios, batch.variations, batch.keys)
    if strategy == "vmap":
        out = dispatch_vmap(rollout, args, n, devices, pad_to)

        def result():
            traj = jax.tree_util.tree_map(lambda x: to_host(x)[:n], out)
            if progress:
                progress(n, n)
            return traj
        return result
    traj = _run_loop(rollout, args, n, devices, Counter(n, progress))
    return lambda: traj


def run_batch(rollout: Callable, sp, batch: Batch, **kw):
    """Every rollout of the batch under the same parameters (see run_items for the keywords)."""
    return run_items(rollout, broadcast_params(sp, batch.keys.shape[0]), batch, **kw)
