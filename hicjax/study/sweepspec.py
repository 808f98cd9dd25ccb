"""A sweep spec: its base config, axes or variants, rollouts per point and objective (``sweep`` runs it).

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
numbers.
"""

from __future__ import annotations

import copy
import itertools

import numpy as np

from hicjax.core import config as config_mod
from hicjax.core.config import ConfigError
from hicjax.core.helpers import digest, read_yaml, resolve_path, seed_problem, suggest
from hicjax.study import metrics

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
    if obj["metric"] == "failed":  # points.csv counts failures rather than averaging them; they rank a point last
        raise SweepError("objective.metric 'failed' is not averaged per point (a point with a failed rollout ranks "
                         "last under any objective); choose a metric of docs/metrics.md, e.g. would_stop")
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
        if problem := seed_problem(self.seed, "seed"):
            raise SweepError(problem)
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
