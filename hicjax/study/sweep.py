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
import threading
import time
from typing import Callable, NamedTuple

import jax
import numpy as np
import yaml

from hicjax.core import config as config_mod
from hicjax.core.helpers import atomic_write, claim_dir, is_writer, write_csv
from hicjax.sim import scenario
from hicjax.sim.scene import init_data
from hicjax.cycle.batch import (COMPILE_S, TRACE_AHEAD_S, dispatch_vmap, drop_trace, jitted, padded_size,
                                resolve_strategy, start_items, take, to_host, vmapped_out_info)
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
    written).  The per-item sizes are one item's record with its inputs and the simulator state, which
    dominates the carry.  The record's size comes from a trace that the compile then reuses: the loop form's
    (its first call's), or vmapped, the batched program's at the chunk (``batch.vmapped_out_info``), first
    sized without the record — a sweep's is folded, a few hundred bytes, so on a GPU the carry sets the chunk."""
    item = (plan.params, *take(plan.batch(1, 0), 0))
    nbytes = lambda tree: sum(x.size * x.dtype.itemsize for x in jax.tree_util.tree_leaves(tree))
    carry_b = nbytes(jax.eval_shape(lambda: init_data(plan.scene)))
    if strategy != "vmap":
        traj_b = nbytes(jax.eval_shape(jitted(plan.rollout, "loop"), *item)) + nbytes(item)
        chunk = min(chunk or DEFAULT_CHUNK, items)
        check_memory(traj_b, carry_b, chunk, strategy)
        return chunk
    devices = jax.devices()
    fit = lambda per_item: max(1, int(0.5 * _available_bytes(strategy) // per_item))
    size = lambda c: padded_size(min(c, items), min(c, items), devices)
    traj_b = lambda c: nbytes(vmapped_out_info(plan.rollout, item, size(c), devices)) / size(c) + nbytes(item)
    given, chunk = chunk, min(chunk or fit(nbytes(item) + 8 * carry_b), items)
    check_memory(nbytes(item), carry_b, chunk, strategy)  # a chunk too large even without its record: no trace
    per_item = traj_b(chunk) + 8 * carry_b
    if given is None and chunk * per_item > 0.8 * _available_bytes(strategy):
        drop_trace(plan.rollout, item, size(chunk))  # a record too large for the first guess: traced anew
        chunk = min(fit(per_item), items)
    check_memory(traj_b(chunk), carry_b, chunk, strategy)
    return chunk


class _Inputs:
    """Each point's parameters and scenario batch, made once; points whose scenario settings agree share one
    batch (common random numbers), kept on the host (indexing device arrays item by item costs a transfer each)."""

    def __init__(self, sw: Sweep, plans: list):
        self.sw, self.plans, self.batches, self.points, self.draw_s = sw, plans, {}, {}, 0.0

    def point(self, i: int) -> tuple:
        """(params, Batch of every rollout) of point i."""
        if i not in self.points:
            plan = self.plans[i]
            key = yaml.safe_dump({"scenario": config_mod.to_dict(plan.cfg)["scenario"]})
            if key not in self.batches:
                t0 = time.perf_counter()
                self.batches[key] = jax.device_get(plan.batch(self.sw.rollouts, self.sw.seed))
                self.draw_s += time.perf_counter() - t0
            self.points[i] = (plan.params, self.batches[key])
        return self.points[i]

    def stack(self, part: list) -> tuple:
        """The stacked inputs of the (point, rollout) items ``part``: (params with an item axis, Batch), sliced a
        point at a time (items of one point are contiguous in a part)."""
        runs: list = []  # [point, [rollouts]] in order
        for i, r in part:
            if not runs or runs[-1][0] != i:
                runs.append([i, []])
            runs[-1][1].append(r)
        sps, batches = [], []
        for i, rs in runs:
            sp, batch = self.point(i)
            idx = np.asarray(rs)
            sps.append(jax.tree_util.tree_map(lambda x: np.broadcast_to(np.asarray(x), (len(rs), *np.shape(x))), sp))
            batches.append(jax.tree_util.tree_map(lambda x: np.asarray(x)[idx], batch))
        cat = lambda *xs: np.concatenate(xs)
        return jax.tree_util.tree_map(cat, *sps), jax.tree_util.tree_map(cat, *batches)


class _Simulated(NamedTuple):
    """A chunk whose rollouts are done: its items, their folded records on the host and the seconds spent."""

    part: list
    batch: scenario.Batch  # the items' inputs (host arrays)
    traj: Trajectory  # (len(part), 1, ...) host arrays
    device_s: float  # dispatch to ready (the inputs' padding and transfer included), its compile excluded
    copy_s: float  # device to host
    compile_s: float  # the batched program's compile, when this chunk paid it


def _simulate(plan, part: list, stacked: tuple, strategy: str, chunk: int, progress) -> _Simulated:
    """Runs one chunk to its host arrays (a vmapped program from the device thread; a CPU loop in place)."""
    sps, batch = stacked
    before = dict(COMPILE_S)
    t0 = time.perf_counter()
    if strategy == "vmap":
        out = dispatch_vmap(plan.rollout, (sps, batch.scenarios, batch.variations, batch.keys), len(part),
                            jax.devices(), chunk)
        jax.block_until_ready(out)  # (the dispatch itself may already have waited)
        t1 = time.perf_counter()
        traj = jax.tree_util.tree_map(lambda x: to_host(x)[:len(part)], out)
    else:
        traj = start_items(plan.rollout, sps, batch, strategy=strategy, progress=progress, pad_to=chunk)()
        t1 = time.perf_counter()
    new = [k for k in COMPILE_S if k not in before]
    compile_s = sum(COMPILE_S[k] for k in new)
    ahead = sum(TRACE_AHEAD_S.get(k, 0.0) for k in new)  # its trace, made while the chunk was sized
    return _Simulated(part, batch, traj, t1 - t0 - (compile_s - ahead), time.perf_counter() - t1, compile_s)


class _DeviceThread:
    """One chunk at a time on the devices from a daemon thread: a dispatch of XLA's while loops on a GPU blocks
    until the loop ends, so the host's work on chunk k (metrics, files) and the inputs of chunk k + 1 are done on
    the main thread meanwhile.  A daemon, so an interrupt does not wait for a chunk in flight."""

    def __init__(self, fn: Callable, *args):
        self.done, self.value, self.error = threading.Event(), None, None
        threading.Thread(target=self._run, args=(fn, *args), daemon=True).start()

    def _run(self, fn, *args):
        try:
            self.value = fn(*args)
        except BaseException as e:  # noqa: BLE001 — handed to the main thread by result()
            self.error = e
        self.done.set()

    def result(self):
        while not self.done.wait(0.1):  # waits in short steps, so Ctrl-C reaches the main thread
            pass
        if self.error is not None:
            raise self.error
        return self.value


class _Chunks:
    """Writes each finished chunk's rows to chunks/NNNNN.csv (atomically, so a rerun resumes after it) and logs
    its device and host times apart; counts the items computed and adds up the seconds."""

    def __init__(self, sw: Sweep, out: str, log):
        self.sw, self.out, self.log, self.computed = sw, out, log, 0
        self.fields = ["point", "rollout", "seed", *sw.axes, *metrics.METRIC_NAMES, "failure", *scenario.DESCRIPTORS]
        self.n = len(glob.glob(os.path.join(out, "chunks", "*.csv")))
        self.seconds = {"device": 0.0, "host": 0.0, "compile": 0.0, "sizing": 0.0}

    def finish(self, done: _Simulated, plan) -> None:
        """The rows of a simulated chunk (metrics on the host), written; its times logged."""
        t0 = time.perf_counter()
        described = scenario.describe_batch(done.batch.scenarios, done.batch.variations)
        rows, points = [], [i for i, _ in done.part]
        for i in dict.fromkeys(points):  # a point's items at once (one config each)
            js = [j for j, p in enumerate(points) if p == i]
            ms = metrics.batch_metrics(Trajectory(*(x[js] for x in done.traj)), self.sw.configs[i], plan.spec.dt)
            rows += [(j, {"point": i, "rollout": done.part[j][1], "seed": self.sw.seed, **self.sw.points[i], **m,
                          **described[j]}) for j, m in zip(js, ms)]
        rows = [row for _, row in sorted(rows, key=lambda jr: jr[0])]
        t1 = time.perf_counter()
        write_csv(os.path.join(self.out, "chunks", f"{self.n:05d}.csv"), rows, self.fields)
        host = done.copy_s + time.perf_counter() - t0
        steps = len(done.part) * plan.spec.steps
        self.log(f"chunk {self.n}: {len(done.part)} rollouts, device {done.device_s:.1f} s "
                 f"({steps / max(done.device_s, 1e-9):,.0f} env-steps/s; dispatch to ready, compile excluded), host "
                 f"{host:.1f} s (copy {done.copy_s:.1f}, metrics {t1 - t0:.1f}, write {time.perf_counter() - t1:.1f})")
        self.seconds["device"] += done.device_s
        self.seconds["host"] += host
        self.seconds["compile"] += done.compile_s
        self.n += 1
        self.computed += len(done.part)


def _run_group(sw: Sweep, plan, items: list, inputs: _Inputs, strategy: str, chunks: _Chunks, progress, log
               ) -> None:
    """The items of one static group, chunk by chunk.  Vmapped, chunk k + 1 runs on the device thread while the
    main thread computes chunk k's metrics and writes its file; files keep their order.  An interrupt keeps every
    chunk whose results the main thread had received (the one in flight on the device is lost and recomputed on
    resuming; in a process that goes on, its thread runs to its end)."""
    t0, traced = time.perf_counter(), sum(TRACE_AHEAD_S.values())
    chunk = _group_chunk(plan, sw.chunk, len(items), strategy)
    chunks.seconds["sizing"] += time.perf_counter() - t0 - (sum(TRACE_AHEAD_S.values()) - traced)  # less the
    #                                                                   batched program's trace, counted as compile
    parts = [items[c0:c0 + chunk] for c0 in range(0, len(items), chunk)]
    base = chunks.computed
    shown = lambda c0: (lambda k, _n, b=base + c0: progress(b + k)) if progress else None
    if strategy != "vmap":  # a CPU loop uses every core: nothing to overlap
        for c0, part in zip(range(0, len(items), chunk), parts):
            chunks.finish(_simulate(plan, part, inputs.stack(part), strategy, chunk, shown(c0)), plan)
        return
    pending, done = _DeviceThread(_simulate, plan, parts[0], inputs.stack(parts[0]), strategy, chunk,
                                  None), None
    try:
        for k in range(len(parts)):
            stacked = inputs.stack(parts[k + 1]) if k + 1 < len(parts) else None  # while chunk k runs
            done = pending.result()
            if done.compile_s:
                log(f"compiled the batched rollout in {done.compile_s:.1f} s (not in the rates below)")
            if stacked is not None:
                pending = _DeviceThread(_simulate, plan, parts[k + 1], stacked, strategy, chunk, None)
            current, done = done, None  # written below once (atomically), never again by the finally
            chunks.finish(current, plan)
            if progress:
                progress(base + sum(len(p) for p in parts[:k + 1]))
    finally:
        if done is not None:  # interrupted after its simulation: its rows are still written
            chunks.finish(done, plan)


def run(sw: Sweep, out: str, *, progress=None, strategy: str | None = None, log=print, force: bool = False) -> dict:
    """Runs the missing items of the sweep into ``out`` and writes the tables and plots.  Returns the
    summary dict (also summary.json)."""
    done = prepare(sw, out, force)
    strategy = resolve_strategy(strategy or sw.base_cfg.run.strategy)
    plans = [make_plan(cfg, fold=True) for cfg in sw.configs]  # metrics only: the record folded on the device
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
    timing = {**_rates(chunks, wall, plans[0].spec.steps), "draw_s": inputs.draw_s}
    if chunks.computed:
        log(f"sweep: {chunks.computed} rollouts in {wall:.1f} s, {timing['compile_s']:.1f} s of it compiling: "
            f"{timing['env_steps_per_s_wall']:,.0f} env-steps/s over wall − compile, "
            f"{timing['env_steps_per_s_device']:,.0f} over device time; outside the chunks: the scenarios' draws "
            f"{inputs.draw_s:.1f} s, the chunk's sizing {timing['sizing_s']:.1f} s")
    if not is_writer():  # under jax.distributed, process 0 writes the tables
        return {"computed_now": chunks.computed, "wall_time_s": wall, **timing}
    return finish(sw, out, computed=chunks.computed, wall=wall, strategy=strategy, timing=timing)


def _rates(chunks: _Chunks, wall: float, steps: int) -> dict:
    """The run's seconds (device, host, compile) and env-steps/s over wall − compile and over device time."""
    s, env_steps = chunks.seconds, chunks.computed * steps
    rate = lambda t: env_steps / t if env_steps and t > 0 else None
    return {"device_s": s["device"], "host_s": s["host"], "compile_s": s["compile"], "sizing_s": s["sizing"],
            "env_steps": env_steps,
            "env_steps_per_s_wall": rate(wall - s["compile"]), "env_steps_per_s_device": rate(s["device"])}
