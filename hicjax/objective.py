"""The tuning problem: a spec (``sweeps/tune_*.yaml``), its parameters in boxes, the objective's smooth
terms, and the gradient engines through a rollout.

A spec::

    base: configs/default.yaml
    overrides: {scenario.duration: 4.0}
    params:                               # traced config keys, each mapped to a box
      controller.K2g: {bounds: [10, 200]}               # positive → log scale by default
      factors.p: {bounds: [2, 12], scale: linear}       # linear: a logit on [low, high]
      controller.K1g: {bounds: [0.5, 2.0]}              # a vector: one common scale on its base value
    weights: {force_err: 1.0, peak_force: 0.1, tracking_err: 1000.0}   # the objective (TERMS)
    settle: 0.0                           # [s] scanning windows before this are left out
    engine: forward                       # forward (jacfwd, any solver) or reverse (checkpointed scan)
    window: 0                             # reverse: truncate backpropagation every this many cycles (0: never)
    steps: 20                             # optimizer steps, each on a fresh batch of scenarios
    batch: 4
    lr: 0.05                              # adam, cosine-decayed over the steps, global-norm clipping
    clip: 1.0
    checkpoint_every: 5
    seed: 0
    eval: {rollouts: 16, seed: 1000, search: true}     # held-out comparison (hicjax.tune.evaluate)

Parameters live in an unconstrained z: value = low + (high − low) σ(z) (linear) or
exp(log low + (log high − log low) σ(z)) (log), so every step stays inside the box.  The loss replaces the
tuned leaves of the plan's parameter pytree (``plan.with_values``).  The scan path is fixed at the base
config's design depth (scenario.path_depth), so the gains do not move the target.
"""

from __future__ import annotations

import copy
import dataclasses
import re
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hicjax import config as config_mod
from hicjax import modes, plan, scenario
from hicjax.batch import take
from hicjax.config import ConfigError
from hicjax.helpers import digest, read_yaml, resolve_path, suggest
from hicjax.robot import TAU_RATE_STOP
from hicjax.rollout import Trajectory
from hicjax.scenario import Batch

TERM_UNITS = {"force_err": "N²", "peak_force": "N", "tracking_err": "m", "progress": "1", "null_disturbance": "m²",
              "link_force": "N", "guiding_effort": "N", "tau_rate": "1"}  # the terms of objective_terms
TERMS = tuple(TERM_UNITS)
SPEC_KEYS = ("base", "overrides", "params", "weights", "target_force", "settle", "engine", "window", "steps", "batch",
             "lr", "clip", "checkpoint_every", "seed", "eval")


class TuneError(ConfigError):
    """A problem with a tuning spec or its run directory; the message says what to do."""


# ------------------------------------------------------------------------------------------- objective

def _soft_max(x, beta):
    """(1/β) log mean exp(β x): a smooth maximum, ≤ max(x), → max(x) as β grows."""
    return (jax.nn.logsumexp(beta * x) - jnp.log(x.size)) / beta


def objective_terms(tr: Trajectory, *, target_force, force_limit, scan_T, settle=0.0) -> dict:
    """Smooth surrogates of the metrics of one rollout (Trajectory fields (T, ...)), each a scalar:
      force_err         mean (f_contact − target)² while scanning [N²]
      peak_force        softplus(soft-max of the window force peaks − limit) [N], β = 1/N
      tracking_err      mean ‖p − p_d‖ while scanning [m]
      progress          1 − t_p(T_end)/T (0 when the whole path is scanned)
      null_disturbance  mean ‖p − p_d‖² while avoiding or contacting [m²]
      link_force        soft-max of the doctor–link force [N]
      guiding_effort    mean hand–probe coupling force while guiding [N]
      tau_rate          mean softplus((|τ̇_raw|peak − 1000)/100) over the windows (the law's torque rate over the
                        rate at which Franka's control stops the robot)
    The masks (which mode a window is in) carry no gradient; the values inside them do.  Windows before
    ``settle`` [s] are left out of the scanning terms (the first approach to the neck is a transient)."""
    mode = tr.mode
    mean_in = lambda x, m: jnp.sum(jnp.where(m, x, 0.0)) / jnp.maximum(jnp.sum(m), 1)
    scan = (mode == modes.SCANNING) & (tr.t >= settle)
    err = jnp.linalg.norm(tr.p - tr.p_d, axis=-1)
    null = (mode == modes.AVOIDING) | (mode == modes.CONTACTING)
    return {
        "force_err": mean_in((tr.f_contact - target_force) ** 2, scan),
        "peak_force": jax.nn.softplus(_soft_max(tr.f_z_peak, 1.0) - force_limit),
        "tracking_err": mean_in(err, scan),
        "progress": 1.0 - tr.t_p[-1] / scan_T,
        "null_disturbance": mean_in(err ** 2, null),
        "link_force": _soft_max(tr.link_force_peak, 1.0),
        "guiding_effort": mean_in(tr.grasp_force, mode == modes.GUIDING),
        "tau_rate": jnp.mean(jax.nn.softplus((jnp.max(tr.raw_rate_peak, axis=-1) - TAU_RATE_STOP) / 100.0)),
    }


# ------------------------------------------------------------------------------------------ parameters

@dataclasses.dataclass(frozen=True)
class Param:
    key: str
    low: float
    high: float
    log: bool
    base: object  # the base config's value (a float, or a list for a vector field, whose scale is tuned)
    init: float  # the starting value (a scale for a vector field)

    def value(self, z):
        u = jax.nn.sigmoid(z)
        return (jnp.exp(np.log(self.low) + (np.log(self.high) - np.log(self.low)) * u) if self.log
                else self.low + (self.high - self.low) * u)

    def z_of(self, v: float) -> float:
        u = ((np.log(v) - np.log(self.low)) / (np.log(self.high) - np.log(self.low)) if self.log
             else (v - self.low) / (self.high - self.low))
        return float(np.log(u) - np.log1p(-u))


def _params(spec_params, cfg) -> list[Param]:
    if not isinstance(spec_params, dict) or not spec_params:
        raise TuneError("params: tuning needs at least one parameter (a mapping of traced config keys to "
                        "{bounds: [low, high]})")
    flat = config_mod.fields(cfg)
    out = []
    for key, p in spec_params.items():
        if key not in flat:
            raise TuneError(f"params: unknown config key {key!r}; {suggest(key, sorted(flat))}")
        base, f = flat[key]
        try:
            plan.param_path(key)
        except ConfigError as e:
            raise TuneError(f"params.{key}: only continuous traced fields can be tuned ({e}); sweep it instead") from None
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
        out.append(Param(key, float(b[0]), float(b[1]), scale == "log", base, float(init)))
    return out


def _field_values(params: list[Param], values: dict) -> dict:
    """{key: the config field's value} of the tuned values (a vector field is its base value scaled)."""
    return {p.key: [b * values[p.key] for b in p.base] if isinstance(p.base, list) else values[p.key] for p in params}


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
        if cfg.scenario.path_depth == 0:  # fix the scan path at the base design (the target must not move)
            cfg.scenario.path_depth = scenario.preload_depth(cfg, plan.make_plan(cfg).geometry.neck_k)
        self.base_cfg = cfg
        self.params = _params(spec.get("params"), cfg)
        w = spec.get("weights", {"force_err": 1.0})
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
        self.window = _num(spec, "window", 0, kind=int, minimum=0)
        self.steps = _num(spec, "steps", 20, kind=int, minimum=1)
        self.batch = _num(spec, "batch", 4, kind=int, minimum=1)
        self.lr = _num(spec, "lr", 0.05, positive=True)
        self.clip = _num(spec, "clip", 1.0, positive=True)
        self.checkpoint_every = _num(spec, "checkpoint_every", 5, kind=int, minimum=1)
        self.seed = _num(spec, "seed", 0, kind=int, minimum=0)
        ev = spec.get("eval", {})
        if not isinstance(ev, dict) or set(ev) - {"rollouts", "seed", "search"}:
            raise TuneError(f"eval: expected {{rollouts: N, seed: S, search: true|false}}, got {ev!r}")
        self.eval_rollouts = _num(ev, "rollouts", 16, kind=int, minimum=1)
        self.eval_seed = _num(ev, "seed", 1000 + self.seed, kind=int, minimum=0)
        self.search = bool(ev.get("search", True))
        if self.eval_seed == self.seed:
            raise TuneError("eval.seed must differ from seed: the evaluation is on held-out scenarios")
        self.resolved = {"base_config": config_mod.to_dict(cfg), "params": [
            {"key": p.key, "bounds": [p.low, p.high], "log": p.log, "init": p.init} for p in self.params],
            "weights": self.weights, "target_force": self.target_force, "settle": self.settle, "engine": self.engine, "window": self.window,
            "steps": self.steps, "batch": self.batch, "lr": self.lr, "clip": self.clip, "seed": self.seed}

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

    def column_units(self) -> dict:
        """{column: unit} of the evaluation table: the terms, and each parameter (a vector field is a scale)."""
        flat = config_mod.fields(self.base_cfg)
        units = {f"term_{k}": u for k, u in TERM_UNITS.items()}
        for p in self.params:
            doc = flat[p.key][1].metadata.get("doc", "")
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
    """(z, scenario, variation, key) -> (objective, terms) for one rollout, differentiable in z: the plan's
    parameters with the tuned leaves replaced."""
    cfg = tu.base_cfg

    def loss(z, sc, var, key):
        values = {k: plan.as_float(v) for k, v in _field_values(tu.params, tu.values(z)).items()}
        tr = pl.rollout(plan.with_values(pl.params, values), sc, var, key)[1]
        terms = objective_terms(tr, target_force=tu.target_force, force_limit=cfg.scenario.force_limit,
                                scan_T=cfg.scenario.scan_T, settle=tu.settle)
        # only the weighted terms enter (0 · NaN would poison the sum where an unused term has no derivative)
        return sum(w * terms[k] for k, w in tu.weights.items() if w), terms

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

            def grad(z, sc, var, k):
                g = {}
                for name in z:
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
    """fn over every rollout of the batch (vmap, or a loop on the CPU); per-rollout outputs stacked."""
    n = batch.keys.shape[0]
    if strategy == "vmap":
        if ("vmap", fn) not in _ENGINES:
            _ENGINES[("vmap", fn)] = jax.jit(jax.vmap(fn, in_axes=(None, 0, 0, 0)))
        out = _ENGINES[("vmap", fn)](z, batch.scenarios, batch.variations, batch.keys)
        return jax.tree_util.tree_map(np.asarray, out)
    outs = [jax.tree_util.tree_map(np.asarray, fn(z, *take(batch, i))) for i in range(n)]
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *outs)
