"""`hicjax tune`: gradient-based tuning of traced parameters (gains, thresholds, the shape of b(s)) with optax.

A spec (``sweeps/tune_*.yaml``)::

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
    eval: {rollouts: 16, seed: 1000, search: true}     # held-out comparison (see evaluate)

Parameters live in an unconstrained z: value = low + (high − low) σ(z) (linear) or
exp(log low + (log high − log low) σ(z)) (log), so every step stays inside the box.  The scan path is
fixed at the base config's design depth (scenario.path_depth), so the gains do not move the target.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import itertools
import json
import os
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax
import yaml

from hicjax import config as config_mod
from hicjax import metrics, modes, rollout, scenario
from hicjax.config import ConfigError
from hicjax.experiment import atomic_write
from hicjax.scene import load_scene
from hicjax.sweep import read_spec, resolve_path, write_csv

TERMS = ("force_err", "peak_force", "tracking_err", "progress", "null_disturbance", "link_force",
         "guiding_effort", "tau_rate")
SPEC_KEYS = ("base", "overrides", "params", "weights", "target_force", "settle", "engine", "window", "steps", "batch",
             "lr", "clip", "checkpoint_every", "seed", "eval")
MAX_BAD_STEPS = 3  # consecutive steps without a finite gradient before the run is declared diverged


def _scalar(x):
    """A parameter-space scalar in the default float width (float64 under jax.enable_x64)."""
    return jnp.asarray(x, dtype=float)


class TuneError(ConfigError):
    """A problem with a tuning spec or its run directory; the message says what to do."""


# ------------------------------------------------------------------------------------------- objective

def _soft_max(x, beta):
    """(1/β) log mean exp(β x): a smooth maximum, ≤ max(x), → max(x) as β grows."""
    return (jax.nn.logsumexp(beta * x) - jnp.log(x.size)) / beta


def objective_terms(tr: rollout.Trajectory, *, target_force, force_limit, scan_T, settle=0.0) -> dict:
    """Smooth surrogates of the metrics of one rollout (Trajectory fields (T, ...)), each a scalar:
      force_err         mean (f_contact − target)² while scanning [N²]
      peak_force        softplus(soft-max of the window force peaks − limit) [N], β = 1/N
      tracking_err      mean ‖p − p_d‖ while scanning [m]
      progress          1 − t_p(T_end)/T (0 when the whole path is scanned)
      null_disturbance  mean ‖p − p_d‖² while avoiding or contacting [m²]
      link_force        soft-max of the doctor–link force [N]
      guiding_effort    mean hand–probe coupling force while guiding [N]
      tau_rate          mean softplus((|τ̇|peak − 1000)/100) over the windows (torque rate over Franka's limit)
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
        "tau_rate": jnp.mean(jax.nn.softplus((tr.tau_rate_peak - rollout.TAU_RATE_LIMIT) / 100.0)),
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
    flat = config_mod._flatten(cfg)
    out = []
    for key, p in spec_params.items():
        if key not in flat:
            close = difflib.get_close_matches(key, flat, n=3, cutoff=0.5)
            raise TuneError(f"params: unknown config key {key!r}" + (f"; did you mean {', '.join(close)}?" if close else ""))
        base, f = flat[key]
        if not f.metadata.get("traced") or isinstance(base, (bool, str)):
            raise TuneError(f"params.{key}: only continuous traced fields can be tuned ({key} is "
                            f"{'a choice' if isinstance(base, (bool, str)) else 'static'}; sweep it instead)")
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


def _config_with(cfg, params: list[Param], values: dict):
    """A shallow copy of cfg with the tuned fields set to ``values`` (floats or tracers; vectors scaled)."""
    new = copy.copy(cfg)
    for prm in params:
        sec, name = prm.key.split(".")
        obj = copy.copy(getattr(new, sec))
        v = values[prm.key]
        setattr(obj, name, [b * v for b in prm.base] if isinstance(prm.base, list) else v)
        setattr(new, sec, obj)
    return new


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
                close = difflib.get_close_matches(str(k), SPEC_KEYS, n=2, cutoff=0.5)
                raise TuneError(f"unknown tuning key {k!r}; " + (f"did you mean {', '.join(close)}?" if close
                                                                 else f"valid keys: {', '.join(SPEC_KEYS)}"))
        base = spec.get("base")
        overrides = spec.get("overrides") or {}
        if not isinstance(overrides, dict):
            raise TuneError(f"overrides: expected a mapping of config keys, got {overrides!r}")
        cfg = config_mod.load(resolve_path(base, spec_path) if base else None, overrides)
        geo = scenario.geometry(load_scene())
        if cfg.scenario.path_depth == 0:  # fix the scan path at the base design (the target must not move)
            cfg.scenario.path_depth = scenario.preload_depth(cfg, geo.neck_k)
        self.base_cfg = cfg
        self.params = _params(spec.get("params"), cfg)
        w = spec.get("weights", {"force_err": 1.0})
        if not isinstance(w, dict) or not w:
            raise TuneError(f"weights: expected a mapping of objective terms {list(TERMS)} to weights, got {w!r}")
        for k, v in w.items():
            if k not in TERMS:
                close = difflib.get_close_matches(str(k), TERMS, n=2, cutoff=0.5)
                raise TuneError(f"weights: unknown term {k!r}; " + (f"did you mean {', '.join(close)}?" if close
                                                                   else f"terms: {', '.join(TERMS)}"))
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
        return hashlib.sha256(json.dumps(self.resolved, sort_keys=True).encode()).hexdigest()[:16]

    def loss_digest(self) -> str:
        """What the objective depends on (not the optimizer's settings): tunes that differ only in steps,
        batch, lr, ... share their compiled engines."""
        keys = ("base_config", "params", "weights", "target_force", "settle")
        return hashlib.sha256(json.dumps({k: self.resolved[k] for k in keys}, sort_keys=True).encode()).hexdigest()[:16]

    def z0(self) -> dict:
        return {p.key: _scalar(p.z_of(p.init)) for p in self.params}

    def values(self, z) -> dict:
        return {p.key: p.value(z[p.key]) for p in self.params}

    def config_at(self, z) -> config_mod.Config:
        """The base config with the tuned values (validated, plain floats)."""
        cfg = copy.deepcopy(self.base_cfg)
        vals = {p.key: float(v) for p, v in zip(self.params, self.values(z).values())}
        new = _config_with(cfg, self.params, vals)
        return config_mod.apply_overrides(new, {})


def load(path: str) -> Tune:
    return Tune(read_spec(path, "tuning spec", TuneError), path)


# --------------------------------------------------------------------------------------------- engines

def loss_fn(tu: Tune, rs: rollout.RolloutSpec) -> Callable:
    """(z, scenario, variation, key) -> (objective, terms) for one rollout, differentiable in z."""
    scene = load_scene()
    q1_limits = tuple(scene.mj.jnt_range[0])
    _, ro = rollout.for_spec(scene, rs)
    cfg = tu.base_cfg

    def loss(z, sc, var, key):
        sp = config_mod.study_params(_config_with(cfg, tu.params, tu.values(z)), q1_limits)
        tr = ro(sp, sc, var, key)[1]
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
    rs = rollout.spec(tu.base_cfg)
    if engine == "reverse":
        rs = dataclasses.replace(rs, remat=True, grad_window=tu.window)
    elif engine != "forward":
        raise TuneError(f"engine: {engine!r} is not one of ['forward', 'reverse']")
    directional = engine == "forward" and strategy == "loop"
    key = (rs, engine, directional, tu.loss_digest(), jax.config.jax_enable_x64)
    if key not in _ENGINES:
        loss = loss_fn(tu, rs)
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
        _ENGINES[key] = jax.jit(loss_fn(tu, rollout.spec(tu.base_cfg)))
    return _ENGINES[key]


def _over_batch(fn, z, batch: rollout.Batch, strategy: str):
    """fn over every rollout of the batch (vmap, or a loop on the CPU); per-rollout outputs stacked."""
    n = batch.keys.shape[0]
    if strategy == "vmap":
        if ("vmap", fn) not in _ENGINES:
            _ENGINES[("vmap", fn)] = jax.jit(jax.vmap(fn, in_axes=(None, 0, 0, 0)))
        out = _ENGINES[("vmap", fn)](z, batch.scenarios, batch.variations, batch.keys)
        return jax.tree_util.tree_map(np.asarray, out)
    outs = [jax.tree_util.tree_map(np.asarray, fn(z, *rollout.take(batch, i))) for i in range(n)]
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *outs)


def gradient_cost(tu: Tune, engine: str, batch: rollout.Batch, strategy: str = "loop") -> dict:
    """Wall time [s] of one gradient of one rollout (median of 3 after a warm-up) and the memory [bytes] of the
    compiled program (XLA's memory analysis: temporaries + arguments + outputs), with its compile time."""
    grad, jitted = gradient_fn(tu, engine, strategy)
    z = tu.z0()
    item = rollout.take(batch, 0)
    args = (z, {n: _scalar(1.0) for n in z}, *item) if jitted is not grad else (z, *item)
    t0 = time.perf_counter()
    compiled = jitted.lower(*args).compile()
    t_compile = time.perf_counter() - t0
    jax.block_until_ready(grad(z, *item))
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        jax.block_until_ready(grad(z, *item))
        walls.append(time.perf_counter() - t0)
    ma = compiled.memory_analysis()
    mem = (ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes) if ma is not None else None
    return {"engine": engine, "cycles": rollout.spec(tu.base_cfg).steps, "params": len(z), "compile_s": t_compile,
            "s_per_gradient": float(np.median(walls)), "memory_bytes": mem, "device": str(jax.devices()[0])}


# ------------------------------------------------------------------------------------------------ loop

def _optimizer(tu: Tune):
    return optax.chain(optax.clip_by_global_norm(tu.clip),
                       optax.adam(optax.cosine_decay_schedule(tu.lr, tu.steps, alpha=0.1)))


def run(tu: Tune, out: str, *, log=print, strategy: str | None = None, gradient=None) -> dict:
    """The tuning loop; resumes from ``out``/checkpoint.json when it holds this spec's run.  Returns the
    result dict (also result.json): status ("done" or "diverged"), the best parameters, the history.
    ``gradient`` replaces the batch gradient (z, batch) -> (value, terms, grad, n_bad) (tests)."""
    strategy = rollout.resolve_strategy(strategy or tu.base_cfg.run.strategy)
    os.makedirs(out, exist_ok=True)
    ck_path = os.path.join(out, "checkpoint.json")
    opt = _optimizer(tu)
    z = tu.z0()
    state = opt.init(z)
    history, step0, best = [], 0, None
    if os.path.exists(ck_path):
        with open(ck_path) as fh:
            ck = json.load(fh)
        if ck["digest"] != tu.digest():
            raise TuneError(f"{out!r} holds a different tuning run (digest {ck['digest']} vs {tu.digest()}); "
                            "choose another --out")
        z = {k: _scalar(v) for k, v in ck["z"].items()}
        leaves, treedef = jax.tree_util.tree_flatten(state)
        state = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype=l.dtype) for x, l in
                                                       zip(ck["opt_state"], leaves)])
        history, step0, best = ck["history"], ck["step"], ck["best"]
        log(f"resuming {out} at step {step0} of {tu.steps}")
    else:
        with open(os.path.join(out, "spec.yaml"), "w") as fh:
            yaml.safe_dump({"digest": tu.digest(), **tu.resolved}, fh, sort_keys=False)
    geo = scenario.geometry(load_scene())
    grad_one = gradient_fn(tu, strategy=strategy)[0] if gradient is None else None

    def batch_gradient(z, b):
        v, terms, g = _over_batch(grad_one, z, b, strategy)
        ok = np.isfinite(v) & np.all([np.all(np.isfinite(x.reshape(len(v), -1)), axis=1)
                                      for x in jax.tree_util.tree_leaves(g)], axis=0)
        if not np.any(ok):
            return float("nan"), {k: float("nan") for k in terms}, None, int(len(v))
        mean = lambda x: float(np.mean(x[ok]))
        return mean(v), {k: mean(x) for k, x in terms.items()}, {k: _scalar(np.mean(x[ok])) for k, x in
                                                                  g.items()}, int(np.sum(~ok))

    gradient = gradient or batch_gradient
    status, bad_run = "done", 0

    def checkpoint(step):
        atomic_write(ck_path, json.dumps({
            "digest": tu.digest(), "step": step, "z": {k: float(v) for k, v in z.items()},
            "opt_state": [np.asarray(x).tolist() for x in jax.tree_util.tree_leaves(state)],
            "history": history, "best": best}, indent=1))

    t_start = time.perf_counter()
    for step in range(step0, tu.steps):
        b = rollout.make_batch(tu.base_cfg, geo, tu.batch, tu.seed, first=step * tu.batch)
        t0 = time.perf_counter()
        v, terms, g, n_bad = gradient(z, b)
        vals = {k: float(x) for k, x in tu.values(z).items()}
        rec = {"step": step, "objective": v, **{f"term_{k}": x for k, x in terms.items()}, "bad_rollouts": n_bad,
               "grad_norm": float(optax.tree.norm(g)) if g is not None else float("nan"),
               "s": time.perf_counter() - t0, **vals}
        history.append(rec)
        if g is None or not np.isfinite(rec["grad_norm"]):
            bad_run += 1
            log(f"step {step}: no finite gradient ({n_bad} of {tu.batch} rollouts non-finite); step skipped")
            if bad_run >= MAX_BAD_STEPS:
                status = "diverged"
                log(f"stopping: {bad_run} consecutive steps without a finite gradient (diverged); the last good "
                    f"parameters are kept")
                checkpoint(step + 1)
                break
            continue
        bad_run = 0
        if best is None or v < best["objective"]:
            best = {"step": step, "objective": v, "z": {k: float(x) for k, x in z.items()}, "values": vals}
        updates, state = opt.update(g, state, z)
        z = optax.apply_updates(z, updates)
        log(f"step {step + 1:3d}/{tu.steps}  objective {v:.5g}  |g| {rec['grad_norm']:.3g}  "
            + "  ".join(f"{k}={x:.4g}" for k, x in vals.items())
            + f"  ({rec['s']:.1f} s{', ' + str(n_bad) + ' bad rollouts skipped' if n_bad else ''})")
        if (step + 1) % tu.checkpoint_every == 0 or step + 1 == tu.steps:
            checkpoint(step + 1)
    wall = time.perf_counter() - t_start
    final = {k: float(x) for k, x in tu.values(z).items()}
    if history:
        write_csv(os.path.join(out, "history.csv"), history, list(history[0]))
    result = {"status": status, "steps_done": len(history), "wall_time_s": wall, "final": final,
              "final_z": {k: float(v) for k, v in z.items()}, "best": best, "engine": tu.engine, "history": history}
    if best is not None:
        cfg = tu.config_at({k: _scalar(v) for k, v in best["z"].items()})
        with open(os.path.join(out, "best.yaml"), "w") as fh:
            fh.write(f"# tuned by hicjax tune ({out}), best batch objective {best['objective']:.5g} at step "
                     f"{best['step']}: {best['values']}\n")
            yaml.safe_dump(config_mod.to_dict(cfg), fh, sort_keys=False)
    atomic_write(os.path.join(out, "result.json"), json.dumps(result, indent=1))
    return result


# ---------------------------------------------------------------------------------- held-out evaluation

def _search_points(tu: Tune, n_points: int, kind: str, rng) -> list[dict]:
    """z of n_points random draws in the box (uniform in each parameter's scale), or of a grid with
    ⌊n_points^(1/d)⌋ levels per parameter."""
    if kind == "random":
        return [{p.key: _scalar(p.z_of(v)) for p in tu.params for v in [
            float(np.exp(rng.uniform(np.log(p.low), np.log(p.high)))) if p.log else float(rng.uniform(p.low, p.high))]}
            for _ in range(n_points)]
    levels = max(1, int(np.floor(n_points ** (1.0 / len(tu.params)) + 1e-9)))
    axes = []
    for p in tu.params:  # interior levels: the box's centres of `levels` equal cells (σ⁻¹ of the edges is ±inf)
        u = (np.arange(levels) + 0.5) / levels
        axes.append([p.key, np.log(u) - np.log1p(-u)])
    return [{k: _scalar(z) for (k, _), z in zip(axes, combo)} for combo in itertools.product(*(a[1] for a in axes))]


def evaluate(tu: Tune, tuned_z: dict, *, strategy: str | None = None, log=print) -> list[dict]:
    """The objective of the base config, the tuned parameters, and the best of a random and of a grid search
    that simulate as many rollouts as the tuning did (steps × batch, on training scenarios), all on
    eval.rollouts held-out scenarios (eval.seed).  Returns one row per candidate."""
    strategy = rollout.resolve_strategy(strategy or tu.base_cfg.run.strategy)
    f = value_fn(tu)
    geo = scenario.geometry(load_scene())
    cands = {"base config": tu.z0(), "tuned": {k: _scalar(v) for k, v in tuned_z.items()}}
    budget = tu.steps * tu.batch
    if tu.search:
        train = rollout.make_batch(tu.base_cfg, geo, tu.batch, tu.seed)
        rng = np.random.default_rng(tu.seed)
        for kind in ("random", "grid"):
            pts = _search_points(tu, max(1, budget // tu.batch), kind, rng)
            scores = [float(np.nanmean(_over_batch(f, z, train, strategy)[0])) for z in pts]
            i = int(np.nanargmin(scores))
            log(f"{kind} search: {len(pts)} points × {tu.batch} rollouts; best training objective {scores[i]:.5g}")
            cands[f"best of {kind} search ({len(pts)} points)"] = pts[i]
    held = rollout.make_batch(tu.base_cfg, geo, tu.eval_rollouts, tu.eval_seed)
    rows = []
    for name, z in cands.items():
        v, terms = _over_batch(f, z, held, strategy)
        s = metrics.stats(v)
        rows.append({"candidate": name, "objective_mean": s.get("mean"), "objective_ci95": s.get("ci95"),
                     "nonfinite": int(np.sum(~np.isfinite(v))), **{f"term_{k}": float(np.nanmean(x)) for k, x in terms.items()},
                     **{k: float(x) for k, x in tu.values(z).items()}})
    return rows


def evaluation_table(rows: list[dict]) -> str:
    keys = [k for k in rows[0] if k not in ("candidate", "objective_mean", "objective_ci95", "nonfinite")]
    head = "| candidate | objective (95 % CI) | " + " | ".join(keys) + " |"
    lines = [head, "|" + "---|" * (2 + len(keys))]
    for r in rows:
        ci = r["objective_ci95"] or [float("nan")] * 2
        lines.append(f"| {r['candidate']} | {r['objective_mean']:.4g} [{ci[0]:.4g}, {ci[1]:.4g}] | "
                     + " | ".join(f"{r[k]:.4g}" for k in keys) + " |")
    return "\n".join(lines)
