"""`hicjax sweep`: parameter sweeps from a YAML spec, executed as one batch axis of (point, rollout) items.

The spec (``sweeps/*.yaml``) and its format: ``sweepspec``.

Every point is the base config with its axis values applied (validated as any config).  Rollout r of every
point draws its scenario from (seed, r) as ``hicjax run`` does, so points are compared on common random
numbers and a point's rows equal a ``hicjax run`` of that point.  Points whose static fields (those that fix
the rollout's shapes or code paths: ``rollout.RolloutSpec``) agree share one compile; a static axis gives one
compile per value, compiled ahead of the first chunk and timed apart.  The items of a group run chunk by
chunk (``batch.start_items``: vmapped and sharded over all devices on a GPU, where the next chunk simulates
while the host computes the previous one's metrics and writes them; a loop of one compiled rollout on a CPU);
each finished chunk is written atomically to ``chunks/``, so an interrupted sweep resumes where it stopped
and repeats nothing.
"""

from __future__ import annotations

import glob
import os
import time
from typing import Callable

import jax
import numpy as np
import yaml

from hicjax.core import config as config_mod
from hicjax.core.helpers import atomic_write, claim_dir, is_writer, write_csv
from hicjax.sim import scenario
from hicjax.sim.scene import init_data
from hicjax.cycle.batch import COMPILE_S, jitted, resolve_strategy, start_items, take
from hicjax.cycle.plan import make_plan
from hicjax.cycle.rollout import Trajectory
from hicjax.study import metrics
from hicjax.study.sweepout import finish, read_chunks
from hicjax.study.sweepspec import DEFAULT_CHUNK, Sweep, SweepError

def _available_bytes(strategy: str) -> int:
    """Memory the chunk may use: the first device's free memory on an accelerator, else the host's
    available memory."""
    if strategy == "vmap" and jax.default_backend() != "cpu":
        st = jax.devices()[0].memory_stats() or {}
        if "bytes_limit" in st:
            return int(st["bytes_limit"] - st.get("bytes_in_use", 0)) * len(jax.devices())
    with open("/proc/meminfo") as fh:
        info = dict(line.split(":", 1) for line in fh)
    return int(info["MemAvailable"].split()[0]) * 1024


def check_memory(traj_bytes: int, carry_bytes: int, chunk: int, strategy: str, available: int | None = None) -> None:
    """Refuses a chunk whose results (and, vmapped, whose working set ≈ 8 carries per item, the scan's
    state and its temporaries) would not fit, and suggests a chunk that would."""
    per_item = traj_bytes + (8 * carry_bytes if strategy == "vmap" else 0)
    need = chunk * per_item
    available = _available_bytes(strategy) if available is None else available
    if need > 0.8 * available:
        fit = max(1, int(0.5 * available // per_item))
        raise SweepError(f"a chunk of {chunk} rollouts needs about {need / 2**30:.1f} GiB "
                         f"({per_item / 2**20:.2f} MiB each) but {available / 2**30:.1f} GiB are available; "
                         f"use --chunk {fit} or fewer")


OUTPUTS = ("chunks", "rollouts.csv", "points.csv", "paired.csv", "best.yaml", "sweep.png", "summary.json")


def prepare(sw: Sweep, out: str, force: bool = False) -> dict:
    """Creates ``out``, or resumes it when it holds this very sweep; returns the finished rows.  A non-empty
    directory of anything else is refused unless ``force`` (which replaces its sweep results)."""
    if claim_dir(out, force=force, digest_=sw.digest(), outputs=OUTPUTS):
        return read_chunks(out)
    os.makedirs(os.path.join(out, "chunks"), exist_ok=True)
    atomic_write(os.path.join(out, "spec.yaml"), yaml.safe_dump({"digest": sw.digest(), **sw.resolved}, sort_keys=False))
    return {}


def _group_chunk(plan, chunk: int | None, items: int, strategy: str) -> int:
    """The chunk of one group: the given one, checked by check_memory, or (None) the largest that uses half
    the available memory vmapped (DEFAULT_CHUNK in a CPU loop, where it only sets how often a file is
    written).  The per-item sizes are one item's Trajectory (this trace is cached and reused by the loop
    form's first call) and the simulator state, which dominates the carry."""
    traj = jax.eval_shape(jitted(plan.rollout, "loop"), plan.params, *take(plan.batch(1, 0), 0))
    nbytes = lambda tree: sum(x.size * x.dtype.itemsize for x in jax.tree_util.tree_leaves(tree))
    traj_b, carry_b = nbytes(traj), nbytes(jax.eval_shape(lambda: init_data(plan.scene)))
    if chunk is None:
        per_item = traj_b + (8 * carry_b if strategy == "vmap" else 0)
        chunk = max(1, int(0.5 * _available_bytes(strategy) // per_item)) if strategy == "vmap" else DEFAULT_CHUNK
    chunk = min(chunk, items)
    check_memory(traj_b, carry_b, chunk, strategy)
    return chunk


class _Inputs:
    """Each point's parameters and scenario batch, made once; points whose scenario settings agree share one
    batch (common random numbers), kept on the host (indexing device arrays item by item costs a transfer each)."""

    def __init__(self, sw: Sweep, plans: list):
        self.sw, self.plans, self.batches, self.points = sw, plans, {}, {}

    def __call__(self, i: int, r: int):
        if i not in self.points:
            plan = self.plans[i]
            key = yaml.safe_dump({"scenario": config_mod.to_dict(plan.cfg)["scenario"]})
            if key not in self.batches:
                self.batches[key] = jax.device_get(plan.batch(self.sw.rollouts, self.sw.seed))
            self.points[i] = (plan.params, self.batches[key])
        sp, batch = self.points[i]
        return sp, take(batch, r)


def _start_chunk(sw: Sweep, plan, part: list, inputs: _Inputs, strategy: str, chunk: int, progress) -> Callable:
    """Starts the (point, rollout) items ``part``, all of one static group; returns a function that waits for
    them and returns their metric rows (on a GPU the next chunk runs while the host computes these)."""
    stack = lambda *xs: np.stack([np.asarray(x) for x in xs])
    sps, items = zip(*(inputs(i, r) for i, r in part))
    sc, var, keys = jax.tree_util.tree_map(stack, *items)
    wait = start_items(plan.rollout, jax.tree_util.tree_map(stack, *sps), scenario.Batch(sc, var, keys),
                       strategy=strategy, progress=progress, pad_to=chunk)

    def rows():
        traj = wait()
        out = []
        for j, (i, r) in enumerate(part):
            m = metrics.rollout_metrics(Trajectory(*(x[j] for x in traj)), sw.configs[i], plan.spec.dt)
            out.append({"point": i, "rollout": r, "seed": sw.seed, **sw.points[i], **m,
                        **scenario.describe(*items[j][:2])})
        return out

    return rows


class _Chunks:
    """Writes each finished chunk's rows to chunks/NNNNN.csv (atomically, so a rerun resumes after it) and logs
    its rate; counts the items computed."""

    def __init__(self, sw: Sweep, out: str, log):
        self.out, self.log, self.computed = out, log, 0
        self.fields = ["point", "rollout", "seed", *sw.axes, *metrics.METRIC_NAMES, "failure", *scenario.DESCRIPTORS]
        self.n = len(glob.glob(os.path.join(out, "chunks", "*.csv")))

    def finish(self, started: tuple, steps: int) -> None:
        """``started``: (items, the function that waits for their rows, their start time without compiles)."""
        part, rows_of, t0 = started
        rows = rows_of()
        t_done = time.perf_counter()
        write_csv(os.path.join(self.out, "chunks", f"{self.n:05d}.csv"), rows, self.fields)
        self.log(f"chunk {self.n}: {len(part)} rollouts simulated with their metrics {t_done - t0:.1f} s after "
                 f"their start ({len(part) * steps / (t_done - t0):,.0f} env-steps/s), writing "
                 f"{time.perf_counter() - t_done:.1f} s")
        self.n += 1
        self.computed += len(part)


def _run_group(sw: Sweep, plan, items: list, inputs: _Inputs, strategy: str, chunks: _Chunks, progress, log
               ) -> None:
    """The items of one static group, chunk by chunk; vmapped, a chunk's metrics and file are done on the
    host while the next chunk runs."""
    chunk = _group_chunk(plan, sw.chunk, len(items), strategy)
    compiled, pending, base = dict(COMPILE_S), None, chunks.computed
    for c0 in range(0, len(items), chunk):
        part = items[c0:c0 + chunk]
        shown = (lambda k, _n, b=base + c0: progress(b + k)) if progress else None
        if pending is not None and strategy != "vmap":  # a CPU loop runs at once: nothing to overlap
            chunks.finish(pending, plan.spec.steps)
            pending = None
        t0 = time.perf_counter()
        try:
            rows_of = _start_chunk(sw, plan, part, inputs, strategy, chunk, shown)
        except BaseException:  # interrupted: the previous chunk's results are still written
            if pending is not None:
                chunks.finish(pending, plan.spec.steps)
            raise
        new_compiles = {k: v for k, v in COMPILE_S.items() if k not in compiled}
        if new_compiles:
            log(f"compiled the batched rollout in {sum(new_compiles.values()):.1f} s (not in the rates below)")
            compiled.update(new_compiles)
        started = (part, rows_of, t0 + sum(new_compiles.values()))
        if pending is not None:  # the host's share of the previous chunk, while this one runs
            chunks.finish(pending, plan.spec.steps)
        pending = started
    chunks.finish(pending, plan.spec.steps)


def run(sw: Sweep, out: str, *, progress=None, strategy: str | None = None, log=print, force: bool = False) -> dict:
    """Runs the missing items of the sweep into ``out`` and writes the tables and plots.  Returns the
    summary dict (also summary.json)."""
    done = prepare(sw, out, force)
    strategy = resolve_strategy(strategy or sw.base_cfg.run.strategy)
    plans = [make_plan(cfg) for cfg in sw.configs]
    groups: dict = {}
    for i, plan in enumerate(plans):
        groups.setdefault(id(plan.rollout), []).append(i)  # one rollout function per (scene, RolloutSpec)
    if len(groups) > 1:
        log(f"static axes {sw.static_axes}: {len(groups)} groups of points, one compile each")
    todo = [(i, r) for i in range(len(sw.points)) for r in range(sw.rollouts) if (i, r) not in done]
    log(f"sweep: {len(sw.points)} points × {sw.rollouts} rollouts = {sw.n_items} items; "
        f"{len(done)} already done, {len(todo)} to run; strategy {strategy}, chunk {sw.chunk or 'from memory'}, "
        f"{len(jax.devices())} device(s)")
    inputs, chunks, t_start = _Inputs(sw, plans), _Chunks(sw, out, log), time.perf_counter()
    shown = (lambda k: progress(k, len(todo))) if progress else None
    for members in groups.values():
        items = [it for it in todo if it[0] in set(members)]
        if items:
            _run_group(sw, plans[members[0]], items, inputs, strategy, chunks, shown, log)
    wall = time.perf_counter() - t_start
    if not is_writer():  # under jax.distributed, process 0 writes the tables
        return {"computed_now": chunks.computed, "wall_time_s": wall}
    return finish(sw, out, computed=chunks.computed, wall=wall, strategy=strategy)
