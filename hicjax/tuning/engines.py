"""Estimators of the tuning objective's gradient through a rollout, and its values over batches and candidates:
the pathwise engines (forward or reverse mode), the zeroth-order smoothing, their mix, and the dispatch of a
batch (vmap on a GPU, a loop of one compiled rollout on a CPU).

The estimators (``tu.estimator``):

"pathwise": the derivative of the batch-mean objective through the rollouts (``gradient_fn``);
"zeroth": antithetic Gaussian smoothing in z on the same scenarios (common random numbers),
  g_i = mean_j (F_i(z + σu_ij) − F_i(z − σu_ij)) / (2σ) u_ij over ``directions`` draws u_ij ~ N(0, I) per
  rollout i, the gradient of F smoothed by N(0, σ²I) (2 × directions × batch rollouts);
"mixed": pathwise for every parameter except the switch-only ones (Algorithm 1's thresholds, which move
  only the instant of a discrete mode change: their pathwise derivative is exactly 0), zeroth-order for those;
"alpha": both on the same scenarios for every other parameter, blended per parameter by ``alpha_blend``
  (the α of each step returned in the sixth element, which the history records); the switch-only ones
  zeroth-order alone, as under "mixed".
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.sim.scenario import Batch
from hicjax.cycle import plan
from hicjax.cycle.batch import take
from hicjax.tuning.objective import objective_terms
from hicjax.tuning.tunespec import Tune, TuneError, field_values


def rollout_at(tu: Tune, pl: plan.Plan) -> Callable:
    """(z, scenario, variation, key) -> the Trajectory of one rollout with the plan's parameters' tuned leaves
    replaced by the values at z (differentiable in z)."""
    def trajectory(z, sc, var, key):
        values = {k: plan.as_float(v) for k, v in field_values(tu.params, tu.values(z)).items()}
        return pl.rollout(plan.with_values(pl.params, values), sc, var, key)[1]

    return trajectory


def loss_fn(tu: Tune, pl: plan.Plan) -> Callable:
    """(z, scenario, variation, key) -> (objective, {term or event: value}) for one rollout, differentiable in
    z (``rollout_at``)."""
    cfg = tu.base_cfg
    win = pl.spec.stride * pl.spec.dt
    rollout = rollout_at(tu, pl)

    def loss(z, sc, var, key):
        tr = rollout(z, sc, var, key)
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


def _per_rollout(z) -> bool:
    """Whether some leaf of the parameters z holds one value per rollout ((n,)) rather than one for all (())."""
    return any(np.ndim(v) > 0 for v in jax.tree_util.tree_leaves(z))


def _rows_fn(fn):
    """fn vmapped over the parameters too, one set per rollout (compiled once per fn)."""
    key = ("vmap_candidates", fn)
    if key not in _ENGINES:
        _ENGINES[key] = jax.jit(jax.vmap(fn, in_axes=(0, 0, 0, 0)))
    return _ENGINES[key]


def _rows(z, n: int):
    """Every leaf of the parameters z as (n,) rows: one value per rollout."""
    return jax.tree_util.tree_map(lambda v: jnp.broadcast_to(plan.as_float(v), (n,)), z)


def over_batch(fn, z, batch: Batch, strategy: str):
    """fn over every rollout of the batch (vmap, or on the CPU one compiled rollout from a thread per core);
    per-rollout outputs stacked.  A leaf of the parameter pytree z is one value for every rollout (()) or one per
    rollout ((n,))."""
    n = batch.keys.shape[0]
    if strategy == "vmap":
        if _per_rollout(z):
            out = _rows_fn(fn)(_rows(z, n), batch.scenarios, batch.variations, batch.keys)
            return jax.tree_util.tree_map(np.asarray, out)
        if ("vmap", fn) not in _ENGINES:
            _ENGINES[("vmap", fn)] = jax.jit(jax.vmap(fn, in_axes=(None, 0, 0, 0)))
        out = _ENGINES[("vmap", fn)](z, batch.scenarios, batch.variations, batch.keys)
        return jax.tree_util.tree_map(np.asarray, out)
    at = lambda i: jax.tree_util.tree_map(lambda v: plan.as_float(v[i]) if np.ndim(v) else v, z)
    host = jax.tree_util.tree_map(np.asarray, batch)  # one copy: taking a rollout's inputs from the device is slow
    one = lambda i: jax.tree_util.tree_map(np.asarray, fn(at(i), *take(host, i)))
    outs = [one(0)]  # compiles once, before the threads start (as batch.run_items does)
    with ThreadPoolExecutor(max_workers=max(1, min(os.cpu_count() or 1, n - 1))) as pool:
        outs += list(pool.map(one, range(1, n)))
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *outs)


def over_candidates(fn, zs: list, batch: Batch, strategy: str, group: int = 1) -> list:
    """fn over every rollout of the batch for each parameter set of ``zs``, one list entry per z (as over_batch
    gives it; a leaf one value for all rollouts or one per rollout).  On vmap, ``group`` candidates go into one
    compiled call of group × n rollouts (the last group padded by repeating its last candidate, so one shape
    compiles): at a few hundred rollouts a GPU call costs the cycles' latency, not their count, so this scores
    ``group`` candidates for about the price of one."""
    if strategy != "vmap" or group <= 1:
        return [over_batch(fn, z, batch, strategy) for z in zs]
    n, out = batch.keys.shape[0], []
    inputs = jax.tree_util.tree_map(lambda x: jnp.tile(x, (group,) + (1,) * (x.ndim - 1)),
                                    (batch.scenarios, batch.variations, batch.keys))
    for i in range(0, len(zs), group):
        part = zs[i:i + group]
        part = part + [part[-1]] * (group - len(part))
        Z = jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *[_rows(z, n) for z in part])
        res = jax.tree_util.tree_map(np.asarray, _rows_fn(fn)(Z, *inputs))
        out += [jax.tree_util.tree_map(lambda x: x[j * n:(j + 1) * n], res) for j in range(min(group, len(zs) - i))]
    return out


def _finite_rows(v, g=None) -> np.ndarray:
    """(n,) bool: rollouts whose value (n,) and gradient leaves (n, ...) are all finite."""
    ok = np.isfinite(v)
    for x in jax.tree_util.tree_leaves(g or {}):
        ok &= np.all(np.isfinite(np.asarray(x).reshape(len(v), -1)), axis=1)
    return ok


def alpha_blend(g_path: np.ndarray, g_zero: np.ndarray, z: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """(the blended mean gradient (k,), α (k,)) from per-rollout pathwise and zeroth-order samples (n, k), each
    row one rollout, the rows independent (each rollout its own scenario and its own smoothing directions, so a
    row's zeroth-order sample carries the direction-sampling variance).

    Per parameter the blend α ḡ_path + (1 − α) ḡ_zero of least variance, α = (v_z − c) / (v_p + v_z − 2c) clipped
    to [0, 1], from the variances v_p, v_z of the two means and their covariance c (both come from the same
    scenarios); α = 0 when the two disagree: the paired difference's mean exceeds ``z`` of its standard error,
    which the zeroth-order estimate's unbiasedness for the smoothed objective blames on the pathwise one (a jump
    or a contact it does not see).  After Suh et al., ICML 2022 ("Do differentiable simulators give better
    policy gradients?"), whose α-order estimator picks α by the same variance and bias reasoning."""
    g_path, g_zero = np.asarray(g_path, float), np.asarray(g_zero, float)
    n = g_path.shape[0]
    m_p, m_z = g_path.mean(axis=0), g_zero.mean(axis=0)
    if n < 2:
        return m_z, np.zeros_like(m_z)  # no variance to judge by: the unbiased estimate
    v_p, v_z = g_path.var(axis=0, ddof=1) / n, g_zero.var(axis=0, ddof=1) / n
    c = np.mean((g_path - m_p) * (g_zero - m_z), axis=0) * n / (n - 1) / n
    v_d = np.maximum(v_p + v_z - 2.0 * c, 0.0)  # the variance of the paired difference's mean
    agree = np.abs(m_p - m_z) <= z * np.sqrt(v_d)
    best = np.clip(np.divide(v_z - c, v_d, out=np.ones_like(v_d), where=v_d > 0), 0.0, 1.0)
    alpha = np.where(agree, best, 0.0)
    return alpha * m_p + (1.0 - alpha) * m_z, alpha


def _zeroth_samples(tu: Tune, value_one, z, b: Batch, keys: list, step: int, strategy: str) -> np.ndarray:
    """(n, len(keys)) per-rollout antithetic Gaussian-smoothing gradients in the parameters ``keys``:
    (1 / (2σD)) Σ_j (F_i(z + σu_ij) − F_i(z − σu_ij)) u_ij over D = ``tu.directions`` draws u_ij ~ N(0, I) of
    rollout i's own (so the rows are independent samples; NaN where a shifted rollout is not finite)."""
    n = int(b.keys.shape[0])
    rng = np.random.default_rng([tu.seed, step, 7])
    us = rng.standard_normal((tu.directions, n, len(keys)))
    shifted = [{**z, **{k: np.asarray(z[k], float) + sgn * tu.sigma * u[:, i] for i, k in enumerate(keys)}}
               for u in us for sgn in (1.0, -1.0)]
    vals = [r[0] for r in over_candidates(value_one, shifted, b, strategy, tu.group_for(len(shifted), n))]
    diffs = np.stack([vals[2 * j] - vals[2 * j + 1] for j in range(tu.directions)])  # (directions, n)
    return np.einsum("jn,jnk->nk", diffs, us) / (2.0 * tu.sigma * tu.directions)


def rollouts_per_estimate(tu: Tune, n: int) -> int:
    """The rollouts one gradient estimate on n scenarios simulates (``batch_estimator``): n, and 2 × directions × n
    more when some parameter takes the zeroth-order estimate."""
    return n * (1 + 2 * tu.directions * bool(zeroth_keys(tu)))


def zeroth_keys(tu: Tune) -> list[str]:
    """The parameters that get a zeroth-order estimate: all (zeroth, alpha) or the switch-only ones (mixed)."""
    return [p.key for p in tu.params if tu.estimator in ("zeroth", "alpha") or (tu.estimator == "mixed"
                                                                                and p.switch_only)]


def concat_batches(bs: list) -> Batch:
    """One batch of the rollouts of every batch of ``bs``, in order (axis 0 concatenated)."""
    return bs[0] if len(bs) == 1 else jax.tree_util.tree_map(lambda *x: jnp.concatenate(x), *bs)


def _group_rows(zs: list, ns: list):
    """The parameter sets zs, set g repeated ns[g] times, as one (Σ ns,) row per rollout (``over_batch``)."""
    return jax.tree_util.tree_map(lambda *v: jnp.concatenate(v), *[_rows(z, n) for z, n in zip(zs, ns)])


def over_pairs(fn, zs: list, bs: list, strategy: str, rows: int = 0) -> list:
    """fn over every rollout of batch bs[i] at parameters zs[i], for every i, in as few calls as possible: the
    pairs' rollouts, each with its own parameters, concatenated and cut into calls of ``rows`` rollouts on vmap
    (the last padded by repeating its last rollout, so one shape compiles; 0: all in one call).  Returns one
    entry per pair, as over_batch gives it.  Seeds and methods of a contest, each on its own training batch,
    score together this way."""
    ns = [int(b.keys.shape[0]) for b in bs]
    z, b = _group_rows(zs, ns), concat_batches(bs)
    total = sum(ns)
    if strategy != "vmap" or not rows or rows >= total:
        res = over_batch(fn, z, b, strategy)
    else:
        parts = []
        for i in range(0, total, rows):
            idx = np.minimum(np.arange(i, i + rows), total - 1)  # padded by the last rollout
            take_ = lambda x: x[idx]
            out = over_batch(fn, jax.tree_util.tree_map(take_, z), jax.tree_util.tree_map(take_, b), strategy)
            parts.append(jax.tree_util.tree_map(lambda x: x[:min(rows, total - i)], out))
        res = jax.tree_util.tree_map(lambda *x: np.concatenate(x), *parts)
    edges = np.cumsum([0] + ns)
    return [jax.tree_util.tree_map(lambda x, a=a, e=e: x[a:e], res) for a, e in zip(edges[:-1], edges[1:])]


def batch_estimator(tu: Tune, strategy: str, *, grad_one: Callable | None = None,
                    value_one: Callable | None = None) -> Callable:
    """(z, batch, step) -> (mean objective, {term: mean}, gradient {key: mean} or None, rollouts without a
    finite result, rollouts simulated, {extra history column: value}) by ``tu.estimator``
    (``grouped_estimator`` with one group)."""
    grouped = grouped_estimator(tu, strategy, grad_one=grad_one, value_one=value_one)
    return lambda z, b, step: grouped([z], [b], step)[0]


def grouped_estimator(tu: Tune, strategy: str, *, grad_one: Callable | None = None,
                      value_one: Callable | None = None) -> Callable:
    """(zs, batches, step) -> one estimate per group g (parameters zs[g] on its own batch batches[g]), each as
    ``batch_estimator`` returns it, all groups' rollouts simulated together (one row of parameters per rollout:
    the seeds of a contest in one call).  The estimate, by ``tu.estimator``: the module's docstring.

    ``grad_one`` (z, sc, var, key[, names]) -> (objective, terms, {key: derivative}) and ``value_one``
    (z, sc, var, key) -> (objective, terms) replace the rollout's (tests: a constructed objective, this code).
    """
    names = [p.key for p in tu.params]
    zeroth = zeroth_keys(tu)
    switch = {p.key for p in tu.params if p.switch_only}
    pathwise = [k for k in names if k not in switch and (k not in zeroth or tu.estimator == "alpha")]
    blend = [k for k in pathwise if k in zeroth]
    if pathwise and grad_one is None:
        grad_one = gradient_fn(tu, strategy=strategy)[0]
    value_one = value_one or value_fn(tu)

    def estimate(zs, bs, step):
        ns = [int(b.keys.shape[0]) for b in bs]
        n = sum(ns)
        z, b = (zs[0], bs[0]) if len(zs) == 1 else (_group_rows(zs, ns), concat_batches(bs))
        if pathwise:
            if strategy == "loop" and tu.engine == "forward" and len(pathwise) < len(names):
                one = lambda z_, sc, var, k: grad_one(z_, sc, var, k, names=pathwise)
            else:
                one = grad_one
            v, aux, g = over_batch(one, z, b, strategy)
            g = {k: np.asarray(g[k]).reshape(n) for k in pathwise}
        else:
            (v, aux), g = over_batch(value_one, z, b, strategy), {}
        ok = _finite_rows(v, g)
        g_zero = None
        if zeroth:
            g_zero = _zeroth_samples(tu, value_one, z, b, zeroth, step, strategy)
            ok &= np.all(np.isfinite(g_zero), axis=1)
        edges = np.cumsum([0] + ns)
        return [_group_estimate(v[a:e], {k: np.asarray(x)[a:e] for k, x in aux.items()},
                                {k: x[a:e] for k, x in g.items()}, None if g_zero is None else g_zero[a:e], ok[a:e])
                for a, e in zip(edges[:-1], edges[1:])]

    def _group_estimate(v, aux, g, g_zero, ok):
        n = len(v)
        simulated = n * (1 + (2 * tu.directions if zeroth else 0))
        n_bad = int(np.sum(~ok))
        if not np.any(ok):
            return float("nan"), {k: float("nan") for k in aux}, None, n_bad, simulated, {}
        mean = lambda x: float(np.mean(np.asarray(x)[ok]))
        grad, info = {k: g[k][ok].mean() for k in pathwise}, {}
        if zeroth:
            grad.update(zip(zeroth, g_zero[ok].mean(axis=0)))
        if blend:
            cols = [zeroth.index(k) for k in blend]
            blended, alpha = alpha_blend(np.stack([g[k][ok] for k in blend], axis=1), g_zero[ok][:, cols])
            grad.update(zip(blend, blended))
            info = {f"alpha[{k}]": float(a) for k, a in zip(blend, alpha)}
        grad = {k: plan.as_float(grad[k]) for k in names}
        return mean(v), {k: mean(x) for k, x in aux.items()}, grad, n_bad, simulated, info

    return estimate


def batch_values(tu: Tune, z, b: Batch, strategy: str) -> tuple[np.ndarray, dict]:
    """Per-rollout objective (n,) and {term or event: (n,)} of the parameters z on the batch."""
    return over_batch(value_fn(tu), z, b, strategy)


def batch_values_many(tu: Tune, zs: list, b: Batch, strategy: str) -> list:
    """batch_values for each parameter set of ``zs`` on the same batch, grouped (``over_candidates``)."""
    return over_candidates(value_fn(tu), zs, b, strategy, tu.group_for(len(zs), int(b.keys.shape[0])))
