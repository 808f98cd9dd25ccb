"""The tuning problem: a spec (``sweeps/tune_*.yaml``), its parameters in boxes, the objective's normalized
terms, and the gradient estimators through a rollout.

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
    estimator: pathwise                   # pathwise | zeroth | mixed (zeroth-order for the switch-only parameters)
    smoothing: {sigma: 0.1, directions: 8}   # the zeroth-order estimator's Gaussian smoothing in z
    window: 0                             # reverse: truncate backpropagation every this many cycles (0: never)
    steps: 20                             # optimizer steps, each on a fresh batch of training scenarios
    batch: 4
    lr: 0.05                              # adam, cosine-decayed over the steps, global-norm clipping
    clip: 1.0
    checkpoint_every: 5
    seed: 0
    validation: {rollouts: 16, seed: 500, every: 5}   # a fixed batch that picks the best step
    eval: {rollouts: 16, seed: 1000}                  # held-out scenarios (hicjax.compare)
    search: {grid: [controller.K2g, factors.p], population: 0}   # baselines (hicjax.search)

Parameters live in an unconstrained z: value = low + (high − low) σ(z) (linear) or
exp(log low + (log high − log low) σ(z)) (log), so every step stays inside the box.  The loss replaces the
tuned leaves of the plan's parameter pytree (``plan.with_values``).  The scan path's depth follows each
candidate's own gains and a_f (``scenario.design_depth``, in the rollout) unless the base config fixes
scenario.path_depth, so the defaults are not optimal by construction.
"""

from __future__ import annotations

import copy
import dataclasses
import os
import re
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hicjax import config as config_mod
from hicjax import metrics, modes, plan
from hicjax.batch import take
from hicjax.config import ConfigError
from hicjax.helpers import digest, read_yaml, resolve_path, suggest
from hicjax.robot import TAU_RATE_STOP
from hicjax.rollout import Trajectory
from hicjax.scenario import Batch

# The objective's terms, each the metric over its tolerance (1 = at the tolerance): (kind, definition).
# "hard": a limit the real system enforces (a penalty here; the selection also counts its events, EVENTS).
FORCE_TOL = 2.0  # [N] scan-force error
LEAK_TOL = 0.005  # [m] null-space leakage into the main task
GUIDE_TOL = 10.0  # [N] hand–probe force while guiding
JOINT_TOL = 0.01  # [rad] joint-range excursion (the failure threshold)
TERM_DOCS = {
    "force_err": ("quality", f"mean ((f − f*) / {FORCE_TOL:g} N)² while scanning (after `settle`)"),
    "over_force": ("hard", "patient force limit: time above it [s] / 0.1 s + soft-max excess of the window peaks "
                           "over it [N] / 1 N"),
    "would_stop": ("hard", f"soft count of windows whose raw torque rate exceeds Franka's {TAU_RATE_STOP:g} N m/s"),
    "joint_limit": ("hard", f"soft-max of the joint-range excursion / {JOINT_TOL:g} rad"),
    "rate_margin": ("quality", f"soft-max of the raw torque rate / {TAU_RATE_STOP:g} N m/s (1 = at the stop rate)"),
    "link_force": ("quality", f"soft-max of the doctor–link force / the ISO/TS 15066 hand limit "
                              f"{metrics.ISO_TS_15066_N['hand']:g} N"),
    "guiding_effort": ("quality", f"mean hand–probe force while guiding / {GUIDE_TOL:g} N"),
    "null_leakage": ("quality", f"mean leak (TCP error beyond the compliant yield to the main-task part of the "
                                f"external wrench) in null-space events / {LEAK_TOL * 1e3:g} mm"),
    "incomplete": ("quality", "1 − t_p(end)/T: the part of the scan path not scanned"),
}
TERMS = tuple(TERM_DOCS)
DEFAULT_WEIGHTS = {"force_err": 1.0, "over_force": 10.0, "would_stop": 10.0, "joint_limit": 10.0, "rate_margin": 0.1,
                   "link_force": 1.0, "guiding_effort": 1.0, "null_leakage": 1.0, "incomplete": 1.0}
EVENTS = ("ev_force", "ev_stop", "ev_joint", "ev_nonfinite")  # per rollout: a hard limit crossed (0/1)
SPEC_KEYS = ("base", "overrides", "params", "weights", "target_force", "settle", "engine", "estimator", "smoothing",
             "window", "steps", "batch", "lr", "clip", "checkpoint_every", "seed", "validation", "eval", "search")
ESTIMATORS = ("pathwise", "zeroth", "mixed")
GROUP_ROLLOUTS = 4096  # rollouts per compiled call when candidates are scored together on a GPU


class TuneError(ConfigError):
    """A problem with a tuning spec or its run directory; the message says what to do."""


# ------------------------------------------------------------------------------------------- objective

def _soft_max(x, beta):
    """(1/β) log mean exp(β x): a smooth maximum, ≤ max(x), → max(x) as β grows."""
    return (jax.nn.logsumexp(beta * x) - jnp.log(x.size)) / beta


def objective_terms(tr: Trajectory, *, target_force, force_limit, scan_T, win, settle=0.0) -> dict:
    """The terms of TERM_DOCS for one rollout (Trajectory fields (T, ...), windows of ``win`` [s]), each a
    scalar, and the hard-limit events (EVENTS, 0/1).  The masks (which mode a window is in) carry no gradient;
    the values inside them do.  Windows before ``settle`` [s] are left out of the scanning terms."""
    mode = tr.mode
    mean_in = lambda x, m: jnp.sum(jnp.where(m, x, 0.0)) / jnp.maximum(jnp.sum(m), 1)
    scan = (mode == modes.SCANNING) & (tr.t >= settle)
    null = ((mode == modes.AVOIDING) | (mode == modes.CONTACTING)) & (tr.grasp_force <= 0.0)
    raw = jnp.max(tr.raw_rate_peak, axis=-1)
    f_peak = tr.f_z_peak
    terms = {
        "force_err": mean_in(((tr.f_contact - target_force) / FORCE_TOL) ** 2, scan),
        "over_force": win * jnp.sum(jax.nn.sigmoid((f_peak - force_limit) / 0.5)) / 0.1
                      + jax.nn.softplus(_soft_max(f_peak, 1.0) - force_limit),
        "would_stop": jnp.sum(jax.nn.sigmoid((raw - TAU_RATE_STOP) / 50.0)),
        "joint_limit": _soft_max(tr.q_excursion_peak, 1.0 / JOINT_TOL) / JOINT_TOL,
        "rate_margin": _soft_max(raw, 0.1) / TAU_RATE_STOP,
        "link_force": _soft_max(tr.link_force_peak, 1.0) / metrics.ISO_TS_15066_N["hand"],
        "guiding_effort": mean_in(tr.grasp_force, mode == modes.GUIDING) / GUIDE_TOL,
        "null_leakage": mean_in(tr.leak, null) / LEAK_TOL,
        "incomplete": 1.0 - tr.t_p[-1] / scan_T,
    }
    events = {"ev_force": jnp.any(tr.over_limit_cycles > 0), "ev_stop": jnp.any(tr.would_stop_cycles > 0),
              "ev_joint": jnp.any(tr.limit), "ev_nonfinite": jnp.any(tr.nonfinite)}
    return terms, {k: v.astype(float) for k, v in events.items()}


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
SWITCH_ONLY = ("thresholds.a_ht", "thresholds.a_pt", "thresholds.a_ft", "thresholds.a_nt", "thresholds.a_bt",
               "thresholds.eps")  # read only by the mode tests (with modes.switching = smooth)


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
        init = p.get("init", 1.0 if isinstance(base, list) else base)
        if isinstance(init, bool) or not isinstance(init, (int, float)) or not b[0] < init < b[1]:
            raise TuneError(f"params.{key}: the initial value {init} must lie strictly inside the bounds {b} "
                            f"({'a scale on ' + str(base) if isinstance(base, list) else 'the base config value'})")
        out.append(Param(str(key), field, index, float(b[0]), float(b[1]), scale == "log", base, float(init),
                         field in SWITCH_ONLY and cfg.modes.switching == "smooth"))
    return out


def _field_values(params: list[Param], values: dict) -> dict:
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

def _num(spec, key, default, *, kind=float, minimum=None, positive=False):
    v = spec.get(key, default)
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and (kind is float or isinstance(v, int))
    if not ok or (kind is float and not np.isfinite(v)):
        raise TuneError(f"{key}: expected {'an integer' if kind is int else 'a number'}, got {v!r}"
                        + config_mod.yaml_number_hint(v))
    if positive and not v > 0:
        raise TuneError(f"{key}: must be > 0, got {v!r}")
    if minimum is not None and v < minimum:
        raise TuneError(f"{key}: must be >= {minimum}, got {v!r}")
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
        w = spec.get("weights", DEFAULT_WEIGHTS)
        if not isinstance(w, dict) or not w:
            raise TuneError(f"weights: expected a mapping of objective terms {list(TERMS)} to weights, got {w!r}")
        for k, v in w.items():
            if k not in TERMS:
                raise TuneError(f"weights: unknown term {k!r}; {suggest(k, TERMS, 2)}")
            _num(w, k, None, minimum=0.0)
        self.weights = {k: float(v) for k, v in w.items()}
        self.target_force = _num(spec, "target_force", cfg.scenario.target_force, positive=True)
        self.settle = _num(spec, "settle", 0.0, minimum=0.0)
        self.engine = spec.get("engine", "forward")
        if self.engine not in ("forward", "reverse"):
            raise TuneError(f"engine: {self.engine!r} is not one of ['forward', 'reverse']")
        self.estimator = spec.get("estimator", "pathwise")
        if self.estimator not in ESTIMATORS:
            raise TuneError(f"estimator: {self.estimator!r} is not one of {list(ESTIMATORS)}")
        sm = _sub(spec, "smoothing", ("sigma", "directions"))
        self.sigma = _num(sm, "sigma", 0.1, positive=True)
        self.directions = _num(sm, "directions", 8, kind=int, minimum=1)
        self.window = _num(spec, "window", 0, kind=int, minimum=0)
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
        if len({self.seed, self.val_seed, self.eval_seed}) < 3:
            raise TuneError(f"seed ({self.seed}), validation.seed ({self.val_seed}) and eval.seed ({self.eval_seed}) "
                            "must differ: training, validation and held-out scenarios are disjoint")
        se = _sub(spec, "search", ("grid", "population", "group"))
        keys = [p.key for p in self.params]
        self.grid = se.get("grid", keys[:2])
        if not isinstance(self.grid, list) or not self.grid or set(self.grid) - set(keys):
            raise TuneError(f"search.grid: expected a list of tuned parameters (of {keys}), got {self.grid!r}")
        self.population = _num(se, "population", 0, kind=int, minimum=0)  # CMA-ES λ (0: its default 4 + 3 ln d)
        # candidates scored in one compiled call on vmap (objective.over_candidates); 0: as many as make
        # GROUP_ROLLOUTS rollouts
        self.group = _num(se, "group", 0, kind=int, minimum=0)
        self.resolved = {"base_config": config_mod.to_dict(cfg), "params": [
            {"key": p.key, "bounds": [p.low, p.high], "log": p.log, "init": p.init} for p in self.params],
            "weights": self.weights, "target_force": self.target_force, "settle": self.settle, "engine": self.engine,
            "estimator": self.estimator, "smoothing": {"sigma": self.sigma, "directions": self.directions},
            "window": self.window, "steps": self.steps, "batch": self.batch, "lr": self.lr, "clip": self.clip,
            "seed": self.seed, "validation": {"rollouts": self.val_rollouts, "seed": self.val_seed,
                                              "every": self.val_every}}

    def digest(self) -> str:
        return digest(self.resolved)

    def loss_digest(self) -> str:
        """What the objective depends on (not the optimizer's settings): tunes that differ only in steps,
        batch, lr, ... share their compiled engines."""
        return digest({k: self.resolved[k] for k in ("base_config", "params", "weights", "target_force", "settle")})

    def z0(self) -> dict:
        return {p.key: plan.as_float(p.z_of(p.init)) for p in self.params}

    def values(self, z) -> dict:
        return {p.key: p.value(z[p.key]) for p in self.params}

    def config_at(self, z) -> config_mod.Config:
        """The base config with the tuned values (validated, plain floats)."""
        vals = {k: float(v) for k, v in self.values(z).items()}
        return config_mod.apply_overrides(copy.deepcopy(self.base_cfg), _field_values(self.params, vals))

    def overrides_at(self, z) -> dict:
        """{config key: value} the tuned values change (plain floats; vectors as lists)."""
        vals = {k: float(v) for k, v in self.values(z).items()}
        return {k: [round(float(x), 6) for x in v] if isinstance(v, list) else round(float(v), 6)
                for k, v in _field_values(self.params, vals).items()}

    def group_for(self, k: int) -> int:
        """Candidates per compiled call when ``k`` are scored on one batch (``over_candidates``)."""
        return max(1, min(k, self.group or GROUP_ROLLOUTS // self.batch))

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


def load(path: str, overrides: dict | None = None) -> Tune:
    """The spec at ``path``; ``overrides`` (dotted config keys, e.g. from the command line) apply to the base
    config after the spec's own."""
    spec = read_yaml(path, "tuning spec", TuneError)
    if overrides and isinstance(spec, dict):
        spec = {**spec, "overrides": {**config_mod.dotted(spec.get("overrides") or {}), **overrides}}
    return Tune(spec, path)


# --------------------------------------------------------------------------------------------- engines

def loss_fn(tu: Tune, pl: plan.Plan) -> Callable:
    """(z, scenario, variation, key) -> (objective, {term or event: value}) for one rollout, differentiable in
    z: the plan's parameters with the tuned leaves replaced."""
    cfg = tu.base_cfg
    win = pl.spec.stride * pl.spec.dt

    def loss(z, sc, var, key):
        values = {k: plan.as_float(v) for k, v in _field_values(tu.params, tu.values(z)).items()}
        tr = pl.rollout(plan.with_values(pl.params, values), sc, var, key)[1]
        terms, events = objective_terms(tr, target_force=tu.target_force, force_limit=cfg.scenario.force_limit,
                                        scan_T=cfg.scenario.scan_T, win=win, settle=tu.settle)
        # only the weighted terms enter (0 · NaN would poison the sum where an unused term has no derivative)
        return sum(w * terms[k] for k, w in tu.weights.items() if w), {**terms, **events}

    return loss


_ENGINES: dict = {}


def gradient_fn(tu: Tune, engine: str | None = None, strategy: str = "loop") -> tuple[Callable, Callable]:
    """(grad, jitted) where grad(z, scenario, variation, key) -> (objective, terms, dobjective/dz) for one
    rollout and ``jitted`` is the compiled program it calls, by ``engine``:

    "forward": forward-mode sensitivities, memory independent of the horizon.  On a GPU (strategy vmap)
      jax.jacfwd, all tangents at once; on the CPU (loop) one jvp per parameter dispatched from the host,
      because jacfwd vmaps the tangents and a vmapped mjx.step runs ~100× slower per environment there
      (measured: 86 ms vs 0.7 ms per cycle for one parameter).
    "reverse": value_and_grad through the scan, each cycle checkpointed (jax.checkpoint), optionally
      truncated every ``window`` cycles; needs opt.iterations == 1 (the scene's setting).
    """
    engine = engine or tu.engine
    if engine not in ("forward", "reverse"):
        raise TuneError(f"engine: {engine!r} is not one of ['forward', 'reverse']")
    pl = tu.plan(remat=True, grad_window=tu.window) if engine == "reverse" else tu.plan()
    directional = engine == "forward" and strategy == "loop"
    key = (pl.spec, engine, directional, tu.loss_digest(), jax.config.jax_enable_x64)
    if key not in _ENGINES:
        loss = loss_fn(tu, pl)
        if engine == "reverse":
            def f(z, sc, var, k):
                (v, terms), g = jax.value_and_grad(loss, has_aux=True)(z, sc, var, k)
                return v, terms, g
            jitted = grad = jax.jit(f)
        elif directional:
            jitted = jax.jit(lambda z, dz, sc, var, k: (lambda o: (o[0][0], o[0][1], o[1][0]))(
                jax.jvp(lambda z_: loss(z_, sc, var, k), (z,), (dz,))))

            def grad(z, sc, var, k, names=None):
                g = {}
                for name in (z if names is None else names):
                    dz = {n: jnp.asarray(n == name, jnp.result_type(z[n])) for n in z}
                    v, terms, g[name] = jitted(z, dz, sc, var, k)
                return v, terms, g
        else:
            def f(z, sc, var, k):
                def value_and_aux(z_):
                    v, terms = loss(z_, sc, var, k)
                    return v, (v, terms)

                g, (v, terms) = jax.jacfwd(value_and_aux, has_aux=True)(z)
                return v, terms, g
            jitted = grad = jax.jit(f)
        _ENGINES[key] = (grad, jitted)
    return _ENGINES[key]


def value_fn(tu: Tune) -> Callable:
    """A jitted (z, scenario, variation, key) -> (objective, terms) for one rollout (no gradient)."""
    key = ("value", tu.loss_digest(), jax.config.jax_enable_x64)
    if key not in _ENGINES:
        _ENGINES[key] = jax.jit(loss_fn(tu, tu.plan()))
    return _ENGINES[key]


def over_batch(fn, z, batch: Batch, strategy: str):
    """fn over every rollout of the batch (vmap, or on the CPU one compiled rollout from a thread per core);
    per-rollout outputs stacked."""
    n = batch.keys.shape[0]
    if strategy == "vmap":
        if ("vmap", fn) not in _ENGINES:
            _ENGINES[("vmap", fn)] = jax.jit(jax.vmap(fn, in_axes=(None, 0, 0, 0)))
        out = _ENGINES[("vmap", fn)](z, batch.scenarios, batch.variations, batch.keys)
        return jax.tree_util.tree_map(np.asarray, out)
    one = lambda i: jax.tree_util.tree_map(np.asarray, fn(z, *take(batch, i)))
    outs = [one(0)]  # compiles once, before the threads start (as batch.run_items does)
    with ThreadPoolExecutor(max_workers=max(1, min(os.cpu_count() or 1, n - 1))) as pool:
        outs += list(pool.map(one, range(1, n)))
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *outs)


def over_candidates(fn, zs: list, batch: Batch, strategy: str, group: int = 1) -> list:
    """fn over every rollout of the batch for each parameter set of ``zs``, one list entry per z (as over_batch
    gives it).  On vmap, ``group`` candidates go into one compiled call of group × n rollouts (the last group
    padded by repeating its last candidate, so one shape compiles): at a few hundred rollouts a GPU call costs
    the cycles' latency, not their count, so this scores ``group`` candidates for about the price of one."""
    if strategy != "vmap" or group <= 1:
        return [over_batch(fn, z, batch, strategy) for z in zs]
    n, out = batch.keys.shape[0], []
    key = ("vmap_candidates", fn)
    if key not in _ENGINES:
        _ENGINES[key] = jax.jit(jax.vmap(fn, in_axes=(0, 0, 0, 0)))
    inputs = jax.tree_util.tree_map(lambda x: jnp.tile(x, (group,) + (1,) * (x.ndim - 1)),
                                    (batch.scenarios, batch.variations, batch.keys))
    for i in range(0, len(zs), group):
        part = zs[i:i + group]
        part = part + [part[-1]] * (group - len(part))
        Z = jax.tree_util.tree_map(lambda *x: jnp.repeat(jnp.stack(x), n, axis=0), *part)
        res = jax.tree_util.tree_map(np.asarray, _ENGINES[key](Z, *inputs))
        out += [jax.tree_util.tree_map(lambda x: x[j * n:(j + 1) * n], res) for j in range(min(group, len(zs) - i))]
    return out


def _finite_rows(v, g=None) -> np.ndarray:
    """(n,) bool: rollouts whose value (n,) and gradient leaves (n, ...) are all finite."""
    ok = np.isfinite(v)
    for x in jax.tree_util.tree_leaves(g or {}):
        ok &= np.all(np.isfinite(np.asarray(x).reshape(len(v), -1)), axis=1)
    return ok


def batch_estimator(tu: Tune, strategy: str) -> Callable:
    """(z, batch, step) -> (mean objective, {term: mean}, gradient {key: mean} or None, rollouts without a
    finite result, rollouts simulated) by ``tu.estimator``:

    "pathwise": the derivative of the batch-mean objective through the rollouts (``gradient_fn``);
    "zeroth": antithetic Gaussian smoothing in z on the same scenarios (common random numbers),
      g = mean_j (F(z + σu_j) − F(z − σu_j)) / (2σ) u_j over ``directions`` draws u_j ~ N(0, I), the gradient
      of F smoothed by N(0, σ²I) (2 × directions × batch rollouts);
    "mixed": pathwise for every parameter except the switch-only ones (Algorithm 1's thresholds, which move
      only the instant of a discrete mode change: their pathwise derivative is exactly 0), zeroth-order for those.
    """
    names = [p.key for p in tu.params]
    zeroth = [p.key for p in tu.params if tu.estimator == "zeroth" or (tu.estimator == "mixed" and p.switch_only)]
    pathwise = [k for k in names if k not in zeroth]
    grad_one = gradient_fn(tu, strategy=strategy)[0] if pathwise else None
    value_one = value_fn(tu)

    def estimate(z, b, step):
        n = int(b.keys.shape[0])
        if pathwise:
            if strategy == "loop" and tu.engine == "forward" and len(pathwise) < len(names):
                one = lambda z_, sc, var, k: grad_one(z_, sc, var, k, names=pathwise)
            else:
                one = grad_one
            v, aux, g = over_batch(one, z, b, strategy)
            g = {k: g[k] for k in pathwise}
            simulated = n
        else:
            v, aux = over_batch(value_one, z, b, strategy)
            g, simulated = {}, n
        ok = _finite_rows(v, g)
        if zeroth:
            rng = np.random.default_rng([tu.seed, step, 7])
            us = rng.standard_normal((tu.directions, len(zeroth)))
            shifted = [{**z, **{k: plan.as_float(z[k] + sgn * tu.sigma * u[i]) for i, k in enumerate(zeroth)}}
                       for u in us for sgn in (1.0, -1.0)]
            vals = [r[0] for r in over_candidates(value_one, shifted, b, strategy, tu.group_for(len(shifted)))]
            diffs = np.stack([vals[2 * j] - vals[2 * j + 1] for j in range(tu.directions)])  # (directions, n)
            simulated += 2 * tu.directions * n
            ok &= np.all(np.isfinite(diffs), axis=0)
            est = us.T @ np.mean(diffs[:, ok], axis=1) / (2.0 * tu.sigma * tu.directions) if np.any(ok) else None
        n_bad = int(np.sum(~ok))
        if not np.any(ok):
            return float("nan"), {k: float("nan") for k in aux}, None, n_bad, simulated
        mean = lambda x: float(np.mean(np.asarray(x)[ok]))
        grad = {k: plan.as_float(np.mean(np.asarray(g[k])[ok])) for k in pathwise}
        grad.update({k: plan.as_float(est[i]) for i, k in enumerate(zeroth)})
        return mean(v), {k: mean(x) for k, x in aux.items()}, {k: grad[k] for k in names}, n_bad, simulated

    return estimate


def batch_values(tu: Tune, z, b: Batch, strategy: str) -> tuple[np.ndarray, dict]:
    """Per-rollout objective (n,) and {term or event: (n,)} of the parameters z on the batch."""
    return over_batch(value_fn(tu), z, b, strategy)


def batch_values_many(tu: Tune, zs: list, b: Batch, strategy: str) -> list:
    """batch_values for each parameter set of ``zs`` on the same batch, grouped (``over_candidates``)."""
    return over_candidates(value_fn(tu), zs, b, strategy, tu.group_for(len(zs)))
