"""A tuning spec (``sweeps/tune_*.yaml``): its parameters in boxes, the objective's weights (``objective``),
the gradient engine and estimator (``engines``), the optimizer, the scenario sets and the baselines' budget.

A spec::

    base: configs/default.yaml
    overrides: {scenario.duration: 12.0}
    params:                               # traced config keys, each mapped to a box
      controller.K2g: {bounds: [10, 200]}               # positive → log scale by default
      factors.p: {bounds: [2, 12], scale: linear}       # linear: a logit on [low, high]
      controller.K1g[0:3]: {bounds: [0.5, 2.0]}         # vector components: one common scale on their base values
      thresholds.a_pt: {bounds: [0.2, 0.8]}             # a switch-only parameter (see ``estimator``)
    weights: {force_err: 1.0, over_force: 10.0}         # the objective (TERMS); default DEFAULT_WEIGHTS
    settle: 0.0                           # [s] scanning windows before this are left out
    engine: forward                       # pathwise engine: forward (jacfwd/jvp) or reverse (checkpointed scan)
    estimator: mixed                      # pathwise | zeroth | mixed (zeroth-order for the switch-only parameters)
                                          # | alpha (pathwise and zeroth-order blended; switch-only: zeroth-order)
    smoothing: {sigma: 0.1, directions: 8}   # the zeroth-order estimator's Gaussian smoothing in z
    window: 0                             # reverse: truncate backpropagation every this many cycles (0: never)
    steps: 20                             # optimizer steps, each on a fresh batch of training scenarios
    batch: 4
    lr: 0.05                              # adam, cosine-decayed over the steps, global-norm clipping
    clip: 1.0
    checkpoint_every: 5
    seed: 0
    validation: {rollouts: 16, seed: 500, every: 5}   # a fixed batch that picks the best step
    eval: {rollouts: 16, seed: 1000}                  # held-out scenarios (hicjax.tuning.tune)
    search: {grid: [controller.K2g, factors.p], population: 0, hybrid: false}   # baselines (hicjax.tuning.search);
                                                      # hybrid: also CMA-ES with the gradient steps injected

Parameters live in an unconstrained z: value = low + (high − low) σ(z) (linear) or
exp(log low + (log high − log low) σ(z)) (log), so every step stays inside the box.  The loss replaces the
tuned leaves of the plan's parameter pytree (``plan.with_values``).  The scan path's depth follows each
candidate's own gains and a_f (``stiffness.design_depth``, in the rollout) unless the base config fixes
scenario.path_depth, so the defaults are not optimal by construction.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import re

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core import config as config_mod
from hicjax.core.config import ConfigError
from hicjax.core.helpers import digest, read_yaml, resolve_path, seed_problem, suggest
from hicjax.cycle import plan
from hicjax.tuning.objective import DEFAULT_WEIGHTS, TERMS

SPEC_KEYS = ("base", "overrides", "params", "weights", "target_force", "settle", "engine", "estimator", "smoothing",
             "window", "steps", "batch", "lr", "clip", "checkpoint_every", "seed", "validation", "eval", "search",
             "contest")  # contest: read by hicjax contest (hicjax.tuning.contest), not by hicjax tune
ESTIMATORS = ("pathwise", "zeroth", "mixed", "alpha")
GROUP_ROLLOUTS = 16384  # rollouts per compiled call when candidates are scored together on a GPU (at 4,096 an
# H100 runs the gate at 0.85 M env-steps/s, the fixed per-cycle cost dominating: docs/performance.md)


class TuneError(ConfigError):
    """A problem with a tuning spec or its run directory; the message says what to do."""



# ------------------------------------------------------------------------------------------ parameters

@dataclasses.dataclass(frozen=True)
class Param:
    key: str  # as written in the spec: "section.name" or, for components of a vector field, "section.name[i:j]"
    field: str  # the config key "section.name"
    index: tuple | None  # the components of a vector field it scales (None: a scalar field, or all components)
    low: float
    high: float
    log: bool
    base: object  # the base config's value (a float, or a list for a vector field, whose components are scaled)
    init: float  # the starting value (a scale for a vector field)
    switch_only: bool  # it acts only through Algorithm 1's discrete mode tests (no pathwise derivative)

    def value(self, z):
        u = jax.nn.sigmoid(z)
        return (jnp.exp(np.log(self.low) + (np.log(self.high) - np.log(self.low)) * u) if self.log
                else self.low + (self.high - self.low) * u)

    def z_of(self, v: float) -> float:
        u = ((np.log(v) - np.log(self.low)) / (np.log(self.high) - np.log(self.low)) if self.log
             else (v - self.low) / (self.high - self.low))
        return float(np.log(u) - np.log1p(-u))


_KEY = re.compile(r"^([a-z_0-9]+\.[A-Za-z_0-9]+)(?:\[(\d+)(?::(\d+))?\])?$")
# read only by comparisons: Algorithm 1's mode tests and, under modes.switching = hard, the steps of the stiffness
# schedule at the same thresholds (a comparison's derivative in its threshold is exactly 0 either way)
SWITCH_ONLY = ("thresholds.a_ht", "thresholds.a_pt", "thresholds.a_ft", "thresholds.a_nt", "thresholds.a_bt",
               "thresholds.eps")


def _params(spec_params, cfg) -> list[Param]:
    if not isinstance(spec_params, dict) or not spec_params:
        raise TuneError("params: tuning needs at least one parameter (a mapping of traced config keys to "
                        "{bounds: [low, high]})")
    flat = config_mod.fields(cfg)
    out, taken = [], {}
    for key, p in spec_params.items():
        m = _KEY.match(str(key))
        field = m.group(1) if m else str(key)
        if field not in flat:
            raise TuneError(f"params: unknown config key {key!r}; {suggest(field, sorted(flat))}")
        base, f = flat[field]
        try:
            plan.param_path(field)
        except ConfigError as e:
            raise TuneError(f"params.{key}: only continuous traced fields can be tuned ({e}); sweep it instead") from None
        index = None
        if m and m.group(2) is not None:
            if not isinstance(base, list):
                raise TuneError(f"params.{key}: {field} is a scalar; write {field} without an index")
            lo_i = int(m.group(2))
            hi_i = int(m.group(3)) if m.group(3) is not None else lo_i + 1
            if not 0 <= lo_i < hi_i <= len(base):
                raise TuneError(f"params.{key}: components must lie in [0, {len(base)}) of {field}")
            index = tuple(range(lo_i, hi_i))
        comps = set(index if index is not None else range(len(base) if isinstance(base, list) else 1))
        if comps & taken.get(field, set()):
            raise TuneError(f"params.{key}: overlaps another parameter on the same components of {field}")
        taken[field] = taken.get(field, set()) | comps
        if not isinstance(p, dict) or "bounds" not in p or set(p) - {"bounds", "scale", "init"}:
            raise TuneError(f"params.{key}: expected {{bounds: [low, high], scale: log|linear, init: value}}, got {p!r}")
        b = p["bounds"]
        if (not isinstance(b, list) or len(b) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              for x in b) or not b[0] < b[1]):
            raise TuneError(f"params.{key}.bounds: expected [low, high] with low < high, got {b!r}")
        scale = p.get("scale", "log" if f.metadata.get("positive") or isinstance(base, list) else "linear")
        if scale not in ("log", "linear"):
            raise TuneError(f"params.{key}.scale: {scale!r} is not one of ['log', 'linear']")
        if scale == "log" and b[0] <= 0:
            raise TuneError(f"params.{key}: a log scale needs low > 0, got {b[0]}")
        _check_bounds(cfg, str(key), field, base, comps, b)
        init = p.get("init", 1.0 if isinstance(base, list) else base)
        if isinstance(init, bool) or not isinstance(init, (int, float)) or not b[0] < init < b[1]:
            raise TuneError(f"params.{key}: the initial value {init} must lie strictly inside the bounds {b} "
                            f"({'a scale on ' + str(base) if isinstance(base, list) else 'the base config value'})")
        out.append(Param(str(key), field, index, float(b[0]), float(b[1]), scale == "log", base, float(init),
                         field in SWITCH_ONLY))
    _check_corners(cfg, out)
    return out


RELATED = ("factors.x_top", "factors.x_bottom", "tank.T_min", "tank.T0", "tank.T_max")  # fields config.validate relates


def _check_corners(cfg, params: list[Param]) -> None:
    """Every corner of the box over the tuned fields that config.validate relates to each other (the neck
    region's ends, the tank's floor, start and cap) must be a config it accepts."""
    related = [p for p in params if p.field in RELATED]
    for corner in itertools.product(*[(p.low, p.high) for p in related]):
        values = {p.key: v for p, v in zip(related, corner)}
        try:
            config_mod.apply_overrides(copy.deepcopy(cfg), field_values(related, values))
        except ConfigError as e:
            raise TuneError(f"params: at the corner {values} of the boxes the config is refused ({e}); narrow the "
                            "bounds") from None


def _check_bounds(cfg, key: str, field: str, base, comps: set, bounds: list) -> None:
    """Each end of a parameter's box must be a value its config field accepts (with the rest of the base config):
    checked at load, not when the result is written after the whole tuning."""
    for bound in bounds:
        value = [x * bound if i in comps else x for i, x in enumerate(base)] if isinstance(base, list) else bound
        try:
            config_mod.apply_overrides(copy.deepcopy(cfg), {field: value})
        except ConfigError as e:
            raise TuneError(f"params.{key}.bounds: the end {bound} gives {field} a value the config refuses ({e}); "
                            f"narrow the bounds") from None


def field_values(params: list[Param], values: dict) -> dict:
    """{config key: the field's value} of the tuned values {param key: value}: a scalar field is its value, a
    vector field its base value with the tuned components scaled."""
    out = {}
    for p in params:
        if not isinstance(p.base, list):
            out[p.field] = values[p.key]
            continue
        vec = out.get(p.field, list(p.base))
        idx = p.index if p.index is not None else range(len(p.base))
        out[p.field] = [x * values[p.key] if i in idx else x for i, x in enumerate(vec)]
    return out


# ---------------------------------------------------------------------------------------------- the spec

def _num(spec, key, default, *, kind=float, minimum=None, positive=False, maximum=None, where=""):
    """``spec[key]`` (or ``default``) checked as a finite number of ``kind``; errors name it as WHERE.KEY."""
    v, name = spec.get(key, default), f"{where}.{key}" if where else key
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and (kind is float or isinstance(v, int))
    if not ok or (kind is float and not np.isfinite(v)):
        raise TuneError(f"{name}: expected {'an integer' if kind is int else 'a number'}, got {v!r}"
                        + config_mod.yaml_number_hint(v))
    if positive and not v > 0:
        raise TuneError(f"{name}: must be > 0, got {v!r}")
    if minimum is not None and v < minimum:
        raise TuneError(f"{name}: must be >= {minimum}, got {v!r}")
    if maximum is not None and v > maximum:
        raise TuneError(f"{name}: must be <= {maximum}, got {v!r}")
    return kind(v)


def _sub(spec, key, allowed):
    v = spec.get(key, {})
    if not isinstance(v, dict) or set(v) - set(allowed):
        raise TuneError(f"{key}: expected a mapping with keys {list(allowed)}, got {v!r}")
    return v


class Tune:
    """A resolved tuning spec."""

    def __init__(self, spec: dict, spec_path: str | None = None):
        if not isinstance(spec, dict):
            raise TuneError(f"a tuning spec must be a mapping of keys {list(SPEC_KEYS)}")
        for k in spec:
            if k not in SPEC_KEYS:
                raise TuneError(f"unknown tuning key {k!r}; {suggest(k, SPEC_KEYS, 2)}")
        base = spec.get("base")
        overrides = spec.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise TuneError(f"overrides: expected a mapping of config keys, got {overrides!r}")
        cfg = config_mod.load(resolve_path(base, spec_path, TuneError) if base else None, overrides)
        if cfg.run.physics != "jax":
            raise TuneError(f"run.physics: {cfg.run.physics} has no autodiff (MuJoCo Warp is forward only); tuning "
                            "and gradcheck differentiate the rollout: set run.physics: jax")
        self.base_cfg = cfg
        self.params = _params(spec.get("params"), cfg)
        self._read_objective(spec, cfg)
        self._read_estimator(spec)
        self._read_schedule(spec)
        self._read_search(spec)
        self.resolved = {"base_config": config_mod.to_dict(cfg), "params": [
            {"key": p.key, "bounds": [p.low, p.high], "log": p.log, "init": p.init} for p in self.params],
            "weights": self.weights, "target_force": self.target_force, "settle": self.settle, "engine": self.engine,
            "estimator": self.estimator, "smoothing": {"sigma": self.sigma, "directions": self.directions},
            "window": self.window, "steps": self.steps, "batch": self.batch, "lr": self.lr, "clip": self.clip,
            "seed": self.seed, "validation": {"rollouts": self.val_rollouts, "seed": self.val_seed,
                                              "every": self.val_every},
            "eval": {"rollouts": self.eval_rollouts, "seed": self.eval_seed},
            "search": {"grid": self.grid, "population": self.population, "hybrid": self.hybrid}}

    def _read_objective(self, spec: dict, cfg: config_mod.Config) -> None:
        w = spec.get("weights", DEFAULT_WEIGHTS)
        if not isinstance(w, dict) or not w:
            raise TuneError(f"weights: expected a mapping of objective terms {list(TERMS)} to weights, got {w!r}")
        for k, v in w.items():
            if k not in TERMS:
                raise TuneError(f"weights: unknown term {k!r}; {suggest(k, TERMS, 2)}")
            _num(w, k, None, minimum=0.0)
        self.weights = {k: float(v) for k, v in w.items()}
        if not any(self.weights.values()):
            raise TuneError(f"weights: every weight is 0, so the objective would be identically 0; give at least one "
                            f"of {list(TERMS)} a positive weight")
        self.target_force = _num(spec, "target_force", cfg.scenario.target_force, positive=True)
        self.settle = _num(spec, "settle", 0.0, minimum=0.0)

    def _read_estimator(self, spec: dict) -> None:
        self.engine = spec.get("engine", "forward")
        if self.engine not in ("forward", "reverse"):
            raise TuneError(f"engine: {self.engine!r} is not one of ['forward', 'reverse']")
        self.estimator = spec.get("estimator", "pathwise")
        if self.estimator not in ESTIMATORS:
            raise TuneError(f"estimator: {self.estimator!r} is not one of {list(ESTIMATORS)}")
        still = [p.key for p in self.params if p.switch_only]
        if self.estimator == "pathwise" and still:
            raise TuneError(f"estimator: pathwise cannot move {', '.join(still)}: a threshold acts only through "
                            "Algorithm 1's comparisons, so its pathwise derivative is exactly 0; use estimator mixed "
                            "(zeroth-order for the thresholds), alpha or zeroth")
        sm = _sub(spec, "smoothing", ("sigma", "directions"))
        self.sigma = _num(sm, "sigma", 0.1, positive=True)
        self.directions = _num(sm, "directions", 8, kind=int, minimum=1)
        self.window = _num(spec, "window", 0, kind=int, minimum=0)

    def _read_schedule(self, spec: dict) -> None:
        """The optimizer's steps and the three disjoint scenario sets (training, validation, held out)."""
        self.steps = _num(spec, "steps", 20, kind=int, minimum=1)
        self.batch = _num(spec, "batch", 4, kind=int, minimum=1)
        self.lr = _num(spec, "lr", 0.05, positive=True)
        self.clip = _num(spec, "clip", 1.0, positive=True)
        self.checkpoint_every = _num(spec, "checkpoint_every", 5, kind=int, minimum=1)
        self.seed = _num(spec, "seed", 0, kind=int, minimum=0)
        va = _sub(spec, "validation", ("rollouts", "seed", "every"))
        self.val_rollouts = _num(va, "rollouts", 16, kind=int, minimum=1)
        self.val_seed = _num(va, "seed", 500 + self.seed, kind=int, minimum=0)
        self.val_every = _num(va, "every", max(1, self.steps // 10), kind=int, minimum=1)
        ev = _sub(spec, "eval", ("rollouts", "seed"))
        self.eval_rollouts = _num(ev, "rollouts", 16, kind=int, minimum=1)
        self.eval_seed = _num(ev, "seed", 1000 + self.seed, kind=int, minimum=0)
        # gradcheck draws its batches from seed + 100 + r (r < 1000 repeats), the diagnosis from seed + 300
        for key, seed, offset in (("seed", self.seed, 1100), ("validation.seed", self.val_seed, 0),
                                  ("eval.seed", self.eval_seed, 0)):
            if problem := seed_problem(seed, key, offset):
                raise TuneError(problem)
        if len({self.seed, self.val_seed, self.eval_seed}) < 3:
            raise TuneError(f"seed ({self.seed}), validation.seed ({self.val_seed}) and eval.seed ({self.eval_seed}) "
                            "must differ: training, validation and held-out scenarios are disjoint")

    def _read_search(self, spec: dict) -> None:
        se = _sub(spec, "search", ("grid", "population", "group", "hybrid"))
        keys = [p.key for p in self.params]
        self.grid = se.get("grid", keys[:2])
        if (not isinstance(self.grid, list) or not self.grid or not all(isinstance(k, str) for k in self.grid)
                or set(self.grid) - set(keys) or len(set(self.grid)) < len(self.grid)):
            raise TuneError(f"search.grid: expected a list of distinct tuned parameters (of {keys}), got {self.grid!r}")
        self.population = _num(se, "population", 0, kind=int, minimum=0)  # CMA-ES λ (0: its default 4 + 3 ln d)
        if self.population == 1:
            raise TuneError("search.population: CMA-ES ranks at least 2 candidates a generation; give 2 or more "
                            "(0: its default 4 + 3 ln d)")
        self.hybrid = se.get("hybrid", False)  # also CMA-ES with the gradient steps injected (search.HYBRID)
        if not isinstance(self.hybrid, bool):
            raise TuneError(f"search.hybrid: expected true or false, got {self.hybrid!r}")
        # candidates scored in one compiled call on vmap (engines.over_candidates); 0: as many as make
        # GROUP_ROLLOUTS rollouts
        self.group = _num(se, "group", 0, kind=int, minimum=0)

    def digest(self) -> str:
        return digest(self.resolved)

    def loss_digest(self) -> str:
        """What the objective depends on (not the optimizer's settings nor the start point): tunes that differ
        only in steps, batch, lr, params' init ... share their compiled engines."""
        params = [{k: v for k, v in p.items() if k != "init"} for p in self.resolved["params"]]
        return digest({"params": params, **{k: self.resolved[k] for k in ("base_config", "weights", "target_force",
                                                                            "settle")}})

    def z0(self) -> dict:
        return {p.key: plan.as_float(p.z_of(p.init)) for p in self.params}

    def values(self, z) -> dict:
        return {p.key: p.value(z[p.key]) for p in self.params}

    def config_at(self, z) -> config_mod.Config:
        """The base config with the tuned values (validated, plain floats)."""
        vals = {k: float(v) for k, v in self.values(z).items()}
        return config_mod.apply_overrides(copy.deepcopy(self.base_cfg), field_values(self.params, vals))

    def overrides_at(self, z) -> dict:
        """{config key: value} the tuned values change (plain floats; vectors as lists)."""
        vals = {k: float(v) for k, v in self.values(z).items()}
        return {k: [round(float(x), 6) for x in v] if isinstance(v, list) else round(float(v), 6)
                for k, v in field_values(self.params, vals).items()}

    def group_for(self, k: int, n: int | None = None) -> int:
        """Candidates per compiled call when ``k`` are scored on one batch of ``n`` rollouts (default: the spec's
        batch) (``over_candidates``)."""
        most = max(1, min(k, self.group or GROUP_ROLLOUTS // (n or self.batch)))
        calls = -(-k // most)
        return -(-k // calls)  # the calls balanced: 65 at most 64 a call go as 2 × 33, not 64 + 1 padded to 64

    def rollout_steps(self) -> int:
        """Simulated env-steps (control cycles) of one rollout."""
        return self.plan().spec.steps

    def column_units(self) -> dict:
        """{column: unit} of the evaluation table: the terms, and each parameter (a vector field is a scale)."""
        flat = config_mod.fields(self.base_cfg)
        units = {f"term_{k}": "1" for k in TERMS}
        for p in self.params:
            doc = flat[p.field][1].metadata.get("doc", "")
            units[p.key] = "scale" if isinstance(p.base, list) else (re.findall(r"\[([^\]]*)\]", doc) or [""])[0]
        return units

    def plan(self, **spec_changes) -> plan.Plan:
        return plan.make_plan(self.base_cfg, **spec_changes)


REPLICATE_STRIDE = 10_000  # replicate k draws its training and validation scenarios from seeds + k × this


def load(path: str, overrides: dict | None = None, replicate: int = 0, **changes) -> Tune:
    """The spec at ``path``; ``overrides`` (dotted config keys, e.g. from the command line) apply to the base
    config after the spec's own; ``changes`` replace top-level spec keys (the contest's estimator per method).  ``replicate`` k > 0: the same problem on other training and validation streams
    (seed and validation.seed + k × REPLICATE_STRIDE; the search's draws follow the seed) and the same held-out
    scenarios (eval.seed as replicate 0 has it), so that replicates of one method compare on one table."""
    spec = read_yaml(path, "tuning spec", TuneError)
    if changes and isinstance(spec, dict):
        spec = {**spec, **changes}
    if overrides and isinstance(spec, dict):
        spec = {**spec, "overrides": {**config_mod.dotted(spec.get("overrides") or {}), **overrides}}
    if replicate and isinstance(spec, dict):
        base = Tune(spec, path)  # replicate 0's seeds, each checked
        spec = {**spec, "seed": base.seed + replicate * REPLICATE_STRIDE,
                "validation": {**(spec.get("validation") or {}), "seed": base.val_seed + replicate * REPLICATE_STRIDE},
                "eval": {**(spec.get("eval") or {}), "seed": base.eval_seed}}
    return Tune(spec, path)
