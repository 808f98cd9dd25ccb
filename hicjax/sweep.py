"""`hicjax sweep`: parameter sweeps from a YAML spec, executed as one batch axis of (point, rollout) items.

A spec (``sweeps/*.yaml``)::

    base: configs/default.yaml        # optional; the embedded default otherwise
    overrides: {scenario.duration: 4.0}
    axes:                             # config keys → values
      factors.f_0: [8.0, 12.0, 16.0]            # an explicit list
      controller.K2g: {linspace: [10, 100, 4]}  # or logspace: [low, high, n] (geometric)
      factors.r_h: {uniform: [0.05, 0.2], n: 6} # or loguniform; drawn from the spec's seed
    combine: grid                     # grid (Cartesian product) or zip (axes of equal length)
    # or, instead of axes, named variants (one point each: the base config with the variant's overrides):
    # variants: {default: {}, hard_switching: {modes.switching: hard}, no_tau_d: {controller.tau_d: false}}
    rollouts: 4                       # randomized rollouts per point (the same seeds at every point)
    seed: 0
    objective: {metric: scan_force_rms_err, goal: min}
    chunk: 64                         # items per compiled call / per file written (default: from memory on a GPU)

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

import copy
import csv
import glob
import itertools
import json
import os
import time
from typing import Callable

import jax
import numpy as np
import yaml

from hicjax import config as config_mod
from hicjax import metrics, scenario
from hicjax.batch import COMPILE_S, jitted, resolve_strategy, start_items, take
from hicjax.config import ConfigError
from hicjax.helpers import (atomic_write, claim_dir, digest, is_writer, parse_cell, read_yaml, resolve_path, suggest,
                            write_csv)
from hicjax.plan import make_plan
from hicjax.rollout import Trajectory
from hicjax.statistics import mean_interval, paired
from hicjax.scene import init_data

SPEC_KEYS = ("base", "overrides", "axes", "variants", "combine", "rollouts", "seed", "objective", "chunk")
RANGE_FORMS = ("linspace", "logspace", "uniform", "loguniform")
DEFAULT_CHUNK = 64


class SweepError(ConfigError):
    """A problem with a sweep spec or its run directory; the message says what to do."""


# ---------------------------------------------------------------------------------------------- the spec

def _number(key, x, what):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
        raise SweepError(f"axes.{key}: {what} must be a finite number, got {x!r}")
    return float(x)


def _count(key, n):
    if isinstance(n, bool) or not isinstance(n, int):
        raise SweepError(f"axes.{key}: the number of points must be an integer, got {n!r}")
    if n < 1:
        raise SweepError(f"axes.{key}: an axis needs at least one point, got n = {n}")
    return n


def _dotted_axes(tree: dict, prefix: str = "") -> dict:
    """{'factors': {'f_0': [..]}} -> {'factors.f_0': [..]}; a mapping with a range form is a leaf."""
    out = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not set(v) & set(RANGE_FORMS):
            out.update(_dotted_axes(v, key + "."))
        elif isinstance(v, (list, dict)):
            out[key] = v
        else:
            raise SweepError(f"axes.{key}: expected a list of values or a range mapping, got {v!r} "
                             f"(a single value belongs in overrides)")
    return out


def axis_values(key: str, ax, rng: np.random.Generator) -> list:
    """The values of one axis: an explicit list, or {linspace|logspace: [low, high, n]}, or
    {uniform|loguniform: [low, high], n: N} drawn from ``rng``."""
    if isinstance(ax, list):
        if not ax:
            raise SweepError(f"axes.{key}: the axis is empty; give at least one value")
        return list(ax)
    if not isinstance(ax, dict) or len(set(ax) & set(RANGE_FORMS)) != 1:
        raise SweepError(f"axes.{key}: expected a list of values or a mapping with one of {list(RANGE_FORMS)}, "
                         f"got {ax!r}")
    form = next(f for f in RANGE_FORMS if f in ax)
    extra = set(ax) - {form, "n"}
    if extra:
        raise SweepError(f"axes.{key}: unknown keys {sorted(extra)} (an axis takes {form} and, for draws, n)")
    arg = ax[form]
    if form in ("linspace", "logspace"):
        if not isinstance(arg, list) or len(arg) != 3:
            raise SweepError(f"axes.{key}: {form} takes [low, high, n], got {arg!r}")
        lo, hi, n = _number(key, arg[0], "low"), _number(key, arg[1], "high"), _count(key, arg[2])
    else:
        if not isinstance(arg, list) or len(arg) != 2 or "n" not in ax:
            raise SweepError(f"axes.{key}: {form} takes [low, high] and n, got {ax!r}")
        lo, hi, n = _number(key, arg[0], "low"), _number(key, arg[1], "high"), _count(key, ax["n"])
    if lo > hi:
        raise SweepError(f"axes.{key}: low {lo} is above high {hi}")
    if form.startswith("log") and not lo > 0:
        raise SweepError(f"axes.{key}: {form} needs low > 0, got {lo}")
    if form == "linspace":
        v = np.linspace(lo, hi, n)
    elif form == "logspace":
        v = np.geomspace(lo, hi, n)
    elif form == "uniform":
        v = rng.uniform(lo, hi, n)  # U(low, high)
    else:
        v = np.exp(rng.uniform(np.log(lo), np.log(hi), n))  # log-uniform on [low, high]
    return [float(x) for x in v]


def _int(spec, key, default, *, minimum):
    v = spec.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int):
        raise SweepError(f"{key}: expected an integer, got {v!r}")
    if v < minimum:
        raise SweepError(f"{key}: must be >= {minimum}, got {v}")
    return v


def _objective(obj) -> dict:
    if not isinstance(obj, dict) or set(obj) - {"metric", "goal"} or "metric" not in obj:
        raise SweepError(f"objective: expected {{metric: NAME, goal: min|max}}, got {obj!r}")
    if obj["metric"] not in metrics.METRIC_NAMES:
        raise SweepError(f"objective.metric {obj['metric']!r} is not a metric; "
                         f"{suggest(obj['metric'], metrics.METRIC_NAMES)}")
    if obj.get("goal", "min") not in ("min", "max"):
        raise SweepError(f"objective.goal: {obj['goal']!r} is not one of ['min', 'max']")
    return {"metric": obj["metric"], "goal": obj.get("goal", "min")}


def _combine(axes: dict[str, list], combine: str) -> list[dict]:
    """The points of the axes: their Cartesian product (grid), or their values side by side (zip)."""
    if combine == "zip":
        lens = {k: len(v) for k, v in axes.items()}
        if len(set(lens.values())) != 1:
            raise SweepError(f"combine: zip needs axes of equal length, got {lens}")
        combos = list(zip(*axes.values()))
    else:
        combos = list(itertools.product(*axes.values()))
    return [dict(zip(axes, c)) for c in combos]


class Sweep:
    """A resolved spec: the base config, the points (dicts of axis values), their configs and the run
    settings.  ``resolved`` is the plain dict written to spec.yaml (it identifies the sweep on resume)."""

    def __init__(self, spec: dict, spec_path: str | None = None, chunk: int | None = None):
        if not isinstance(spec, dict):
            raise SweepError(f"a sweep spec must be a mapping of keys {list(SPEC_KEYS)}, got {type(spec).__name__}")
        unknown = [k for k in spec if k not in SPEC_KEYS]
        if unknown:
            raise SweepError(f"unknown sweep key {unknown[0]!r}; {suggest(unknown[0], SPEC_KEYS, 2)}")
        base = spec.get("base")
        if base is not None and not isinstance(base, str):
            raise SweepError(f"base: expected a path to a config YAML, got {base!r}")
        overrides = spec.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise SweepError(f"overrides: expected a mapping of config keys, got {overrides!r}")
        self.base_cfg = config_mod.load(resolve_path(base, spec_path, SweepError) if base else None, overrides)
        self.rollouts = _int(spec, "rollouts", 4, minimum=1)
        self.seed = _int(spec, "seed", 0, minimum=0)
        self.chunk = chunk if chunk is not None else (_int(spec, "chunk", DEFAULT_CHUNK, minimum=1) if "chunk" in spec
                                                      else None)  # None: from memory (auto_chunk)
        if self.chunk is not None and (isinstance(self.chunk, bool) or not isinstance(self.chunk, int) or self.chunk < 1):
            raise SweepError(f"chunk: must be a positive integer, got {self.chunk!r}")
        combine = spec.get("combine", "grid")
        if combine not in ("grid", "zip"):
            raise SweepError(f"combine: {combine!r} is not one of ['grid', 'zip']")
        self.objective = _objective(spec.get("objective", {"metric": "scan_force_rms_err", "goal": "min"}))
        axes, variants = spec.get("axes"), spec.get("variants")
        valid = config_mod.valid_keys()
        if variants is not None:
            if axes is not None:
                raise SweepError("a sweep has either axes or variants, not both")
            self.axes, self.overrides = self._variants(variants, valid)
            self.points = [{"variant": name} for name in self.axes["variant"]]
        else:
            if not isinstance(axes, dict) or not axes:
                raise SweepError("axes: a sweep needs at least one axis (a mapping of config keys to values), "
                                 "or variants")
            self.axes = self._axes(axes, valid, np.random.default_rng(self.seed))
            self.points = _combine(self.axes, combine)
            self.overrides = self.points
        self.configs = []
        for i, (pt, ov) in enumerate(zip(self.points, self.overrides)):
            cfg = copy.deepcopy(self.base_cfg)
            try:
                config_mod.apply_overrides(cfg, ov)
            except ConfigError as e:
                raise SweepError(f"point {i} {pt}: {e}") from None
            self.configs.append(cfg)
        self.combine = combine
        self.resolved = {
            "base_config": config_mod.to_dict(self.base_cfg), "axes": self.axes, "combine": combine,
            "rollouts": self.rollouts, "seed": self.seed, "objective": self.objective,
            "points": self.points, **({"variants": dict(zip(self.axes["variant"], self.overrides))}
                                      if variants is not None else {}),
        }
        static = config_mod.static_keys()
        self.static_axes = sorted({k for ov in self.overrides for k in ov if k in static})

    @staticmethod
    def _check_key(where: str, key: str, valid) -> None:
        if key.startswith("run."):
            raise SweepError(f"{where}.{key}: run settings are not swept; set rollouts, seed and chunk in the spec")
        if key not in valid:
            raise SweepError(f"{where}: unknown config key {key!r}; {suggest(key, valid)}")

    def _axes(self, axes: dict, valid, rng) -> dict[str, list]:
        out = {}
        for key, ax in _dotted_axes(axes).items():
            self._check_key("axes", key, valid)
            out[key] = axis_values(key, ax, rng)
        return out

    def _variants(self, variants, valid) -> tuple[dict, list[dict]]:
        """({"variant": names}, [overrides of each]) of a mapping name → overrides (dotted or nested)."""
        if not isinstance(variants, dict) or not variants:
            raise SweepError(f"variants: expected a mapping of names to config overrides, got {variants!r}")
        overrides = []
        for name, ov in variants.items():
            if not isinstance(ov, dict) and ov is not None:
                raise SweepError(f"variants.{name}: expected a mapping of config keys to values, got {ov!r}")
            flat = config_mod.dotted(ov or {})
            for key in flat:
                self._check_key(f"variants.{name}", key, valid)
            overrides.append(flat)
        return {"variant": [str(n) for n in variants]}, overrides

    @property
    def n_items(self) -> int:
        return len(self.points) * self.rollouts

    def digest(self) -> str:
        return digest(self.resolved)


def load(path: str, chunk: int | None = None, rollouts: int | None = None, overrides: dict | None = None) -> Sweep:
    """The spec at ``path``; ``rollouts`` replaces its rollouts per point (e.g. fewer on a CPU); ``overrides``
    (dotted config keys, e.g. from the command line) apply to the base config after the spec's own."""
    spec = read_yaml(path, "sweep spec", SweepError)
    if isinstance(spec, dict):
        if rollouts is not None:
            spec = {**spec, "rollouts": rollouts}
        if overrides:
            spec = {**spec, "overrides": {**config_mod.dotted(spec.get("overrides") or {}), **overrides}}
    return Sweep(spec, path, chunk)


# -------------------------------------------------------------------------------------------- execution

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


def _row_key(r: dict) -> tuple[int, int]:
    return int(r["point"]), int(r["rollout"])


def _read_chunks(out: str) -> dict:
    rows = {}
    for path in sorted(glob.glob(os.path.join(out, "chunks", "*.csv"))):
        with open(path, newline="") as fh:
            for r in csv.DictReader(fh):
                rows[_row_key(r)] = r
    return rows


OUTPUTS = ("chunks", "rollouts.csv", "points.csv", "paired.csv", "best.yaml", "sweep.png", "summary.json")


def prepare(sw: Sweep, out: str, force: bool = False) -> dict:
    """Creates ``out``, or resumes it when it holds this very sweep; returns the finished rows.  A non-empty
    directory of anything else is refused unless ``force`` (which replaces its sweep results)."""
    if claim_dir(out, force=force, digest_=sw.digest(), outputs=OUTPUTS):
        return _read_chunks(out)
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
            out.append({"point": i, "rollout": r, "seed": sw.seed, **sw.points[i], **m})
        return out

    return rows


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
    fields = ["point", "rollout", "seed", *sw.axes, *metrics.METRIC_NAMES, "failure"]
    n_chunks = len(glob.glob(os.path.join(out, "chunks", "*.csv")))
    inputs = _Inputs(sw, plans)
    t_start, computed = time.perf_counter(), 0
    for members in groups.values():
        mine = set(members)
        items = [it for it in todo if it[0] in mine]
        if not items:
            continue
        plan = plans[members[0]]
        chunk = _group_chunk(plan, sw.chunk, len(items), strategy)
        compiled = dict(COMPILE_S)
        pending, group_base = None, computed

        def finish_chunk(p):
            nonlocal n_chunks, computed
            part, rows_of, t0 = p
            rows = rows_of()
            t_done = time.perf_counter()
            write_csv(os.path.join(out, "chunks", f"{n_chunks:05d}.csv"), rows, fields)
            log(f"chunk {n_chunks}: {len(part)} rollouts simulated with their metrics {t_done - t0:.1f} s after "
                f"their start ({len(part) * plan.spec.steps / (t_done - t0):,.0f} env-steps/s), writing "
                f"{time.perf_counter() - t_done:.1f} s")
            n_chunks += 1
            computed += len(part)

        for c0 in range(0, len(items), chunk):
            part = items[c0:c0 + chunk]
            shown = (lambda k, _n, base=group_base + c0: progress(base + k, len(todo))) if progress else None
            if pending is not None and strategy != "vmap":  # a CPU loop runs at once: nothing to overlap
                finish_chunk(pending)
                pending = None
            t0 = time.perf_counter()
            try:
                rows_of = _start_chunk(sw, plan, part, inputs, strategy, chunk, shown)
            except BaseException:  # interrupted: the previous chunk's results are still written
                if pending is not None:
                    finish_chunk(pending)
                raise
            new_compiles = {k: v for k, v in COMPILE_S.items() if k not in compiled}
            if new_compiles:
                log(f"compiled the batched rollout in {sum(new_compiles.values()):.1f} s (not in the rates below)")
                compiled.update(new_compiles)
            started = (part, rows_of, t0 + sum(new_compiles.values()))
            if pending is not None:  # the host's share of the previous chunk, while this one runs
                finish_chunk(pending)
            pending = started
        finish_chunk(pending)
    wall = time.perf_counter() - t_start
    if not is_writer():  # under jax.distributed, process 0 writes the tables
        return {"computed_now": computed, "wall_time_s": wall}
    return finish(sw, out, computed=computed, wall=wall, strategy=strategy)


# ------------------------------------------------------------------------------------------------ output

def point_table(sw: Sweep, rows: list[dict]) -> list[dict]:
    """One row per point: its axis values, rollouts, failures and, per metric, the rollouts with a value, their
    mean and its 95 % interval."""
    out = []
    for i, pt in enumerate(sw.points):
        mine = [r for r in rows if r["point"] == i]
        ok = [r for r in mine if not r["failed"]]
        row = {"point": i, **pt, "rollouts": len(mine), "failed": len(mine) - len(ok)}
        for m in metrics.METRIC_NAMES:
            if m == "failed":
                continue
            s = mean_interval([r[m] for r in ok])
            row[f"{m}_n"] = s["n"]
            row[f"{m}_mean"] = s.get("mean", float("nan"))
            row[f"{m}_lo"], row[f"{m}_hi"] = s.get("ci95", [float("nan")] * 2)
        out.append(row)
    return out


def paired_table(sw: Sweep, rows: list[dict]) -> list[dict]:
    """Every point against point 0 (the first variant, by convention the default), per metric, on common random
    numbers: rollout r of each point saw the same scenario.  One row per (point, metric): pairs, the mean
    difference point − point 0, its paired 95 % interval, d_z and p (``statistics.paired``); failed rollouts'
    quality metrics are NaN, so their scenarios drop out of both sides, and ``failed`` is compared over all."""
    by_point = {}
    for r in rows:
        by_point.setdefault(r["point"], {})[r["rollout"]] = r
    base = by_point.get(0, {})
    out = []
    for i in range(1, len(sw.points)):
        mine = by_point.get(i, {})
        common = sorted(set(base) & set(mine))
        for m in metrics.METRIC_NAMES:
            x = [float(base[k][m]) for k in common]
            y = [float(mine[k][m]) for k in common]
            p = paired(x, y)
            out.append({"point": i, **sw.points[i], "metric": m, "pairs": p["n"], "diff_mean": p.get("mean", float("nan")),
                        "diff_lo": p.get("ci95", [float("nan")] * 2)[0], "diff_hi": p.get("ci95", [float("nan")] * 2)[1],
                        "d_z": p.get("d_z", float("nan")), "p": p.get("p", float("nan")),
                        "excludes_zero": p.get("excludes_zero", False)})
    return out


def ranked(sw: Sweep, table: list[dict]) -> list[dict]:
    """Points ordered by the objective's mean (best first); points with a failed rollout or no value last."""
    m, sign = sw.objective["metric"] + "_mean", (1.0 if sw.objective["goal"] == "min" else -1.0)
    return sorted(table, key=lambda r: (r["failed"] > 0, not np.isfinite(r[m]),
                                        sign * r[m] if np.isfinite(r[m]) else 0.0))


def finish(sw: Sweep, out: str, *, computed: int, wall: float, strategy: str) -> dict:
    from hicjax import plots

    raw = _read_chunks(out)
    missing = sw.n_items - len(raw)
    if missing:
        raise SweepError(f"{missing} items of {out!r} are missing; rerun the same command to compute them")
    rows = []
    for (i, r), d in sorted(raw.items()):
        row = {k: parse_cell(v) for k, v in d.items()}
        row["failure"] = d["failure"]
        rows.append(row)
    fields = ["point", "rollout", "seed", *sw.axes, *metrics.METRIC_NAMES, "failure"]
    write_csv(os.path.join(out, "rollouts.csv"), rows, fields)
    table = point_table(sw, rows)
    write_csv(os.path.join(out, "points.csv"), table, list(table[0]))
    if len(sw.points) > 1:
        pairs = paired_table(sw, rows)
        write_csv(os.path.join(out, "paired.csv"), pairs, list(pairs[0]))
    best = ranked(sw, table)
    b = best[0]
    cfg = copy.deepcopy(sw.base_cfg)
    config_mod.apply_overrides(cfg, sw.overrides[b["point"]])
    atomic_write(os.path.join(out, "best.yaml"),
                 f"# best point of the sweep in {out} under {sw.objective}: point {b['point']} "
                 f"{sw.points[b['point']]}\n" + yaml.safe_dump(config_mod.to_dict(cfg), sort_keys=False))
    plots.sweep_figure(sw.axes, table, sw.objective, os.path.join(out, "sweep.png"))
    summary = {
        "points": len(sw.points), "rollouts_per_point": sw.rollouts, "items": sw.n_items,
        "computed_now": computed, "wall_time_s": wall, "strategy": strategy, "devices": len(jax.devices()),
        "s_per_item": wall / computed if computed else None, "objective": sw.objective,
        "best": [{k: r[k] for k in ("point", *sw.axes, sw.objective["metric"] + "_mean",
                                    sw.objective["metric"] + "_lo", sw.objective["metric"] + "_hi", "failed")}
                 for r in best[:5]],
    }
    atomic_write(os.path.join(out, "summary.json"), json.dumps(summary, indent=2))
    return summary
