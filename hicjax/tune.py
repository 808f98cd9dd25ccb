"""`hicjax tune`: gradient-based tuning of traced parameters (gains, thresholds, the shape of b(s)) with optax,
on a spec of ``hicjax.objective`` (the problem, its objective and gradient engines), checkpointed and resumable,
and the held-out comparison with a random and a grid search.
"""

from __future__ import annotations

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
from hicjax import plan
from hicjax.batch import resolve_strategy
from hicjax.helpers import atomic_write, claim_dir, write_csv
from hicjax.objective import Tune, gradient_fn, over_batch, value_fn
from hicjax.statistics import mean_interval

MAX_BAD_STEPS = 3  # consecutive steps without a finite gradient before the run is declared diverged


# ------------------------------------------------------------------------------------------------ loop

def _optimizer(tu: Tune):
    return optax.chain(optax.clip_by_global_norm(tu.clip),
                       optax.adam(optax.cosine_decay_schedule(tu.lr, tu.steps, alpha=0.1)))


class _State:
    """The loop's state (parameters z, optimizer state, history, best step), checkpointed as JSON."""

    def __init__(self, tu: Tune, opt, path: str):
        self.tu, self.path = tu, path
        self.z = tu.z0()
        self.opt_state = opt.init(self.z)
        self.history, self.step, self.best = [], 0, None

    def resume(self, log) -> None:
        with open(self.path) as fh:
            ck = json.load(fh)
        self.z = {k: plan.as_float(v) for k, v in ck["z"].items()}
        leaves, treedef = jax.tree_util.tree_flatten(self.opt_state)
        self.opt_state = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype=l.dtype) for x, l in
                                                                zip(ck["opt_state"], leaves)])
        self.history, self.step, self.best = ck["history"], ck["step"], ck["best"]
        log(f"resuming {os.path.dirname(self.path)} at step {self.step} of {self.tu.steps}")

    def save(self, step: int) -> None:
        atomic_write(self.path, json.dumps({
            "digest": self.tu.digest(), "step": step, "z": {k: float(v) for k, v in self.z.items()},
            "opt_state": [np.asarray(x).tolist() for x in jax.tree_util.tree_leaves(self.opt_state)],
            "history": self.history, "best": self.best}, indent=1))


def _batch_gradient(tu: Tune, strategy: str) -> Callable:
    """(z, batch) -> (mean objective, mean terms, mean gradient or None, rollouts without a finite gradient)."""
    grad_one = gradient_fn(tu, strategy=strategy)[0]

    def batch_gradient(z, b):
        v, terms, g = over_batch(grad_one, z, b, strategy)
        ok = np.isfinite(v) & np.all([np.all(np.isfinite(x.reshape(len(v), -1)), axis=1)
                                      for x in jax.tree_util.tree_leaves(g)], axis=0)
        if not np.any(ok):
            return float("nan"), {k: float("nan") for k in terms}, None, int(len(v))
        mean = lambda x: float(np.mean(x[ok]))
        return (mean(v), {k: mean(x) for k, x in terms.items()},
                {k: plan.as_float(np.mean(x[ok])) for k, x in g.items()}, int(np.sum(~ok)))

    return batch_gradient


def _write_result(tu: Tune, out: str, st: _State, status: str, wall: float) -> dict:
    final = {k: float(x) for k, x in tu.values(st.z).items()}
    if st.history:
        write_csv(os.path.join(out, "history.csv"), st.history, list(st.history[0]))
    result = {"status": status, "steps_done": len(st.history), "wall_time_s": wall, "final": final,
              "final_z": {k: float(v) for k, v in st.z.items()}, "best": st.best, "engine": tu.engine,
              "history": st.history}
    if st.best is not None:
        cfg = tu.config_at({k: plan.as_float(v) for k, v in st.best["z"].items()})
        atomic_write(os.path.join(out, "best.yaml"),
                     f"# tuned by hicjax tune ({out}), best batch objective {st.best['objective']:.5g} at step "
                     f"{st.best['step']}: {st.best['values']}\n" + yaml.safe_dump(config_mod.to_dict(cfg), sort_keys=False))
    atomic_write(os.path.join(out, "result.json"), json.dumps(result, indent=1))
    return result


OUTPUTS = ("checkpoint.json", "history.csv", "best.yaml", "result.json", "evaluation.md", "evaluation.json",
           "evaluation.png")


def run(tu: Tune, out: str, *, log=print, strategy: str | None = None, gradient=None, force: bool = False) -> dict:
    """The tuning loop; resumes from ``out``/checkpoint.json when ``out`` holds this spec's run (a non-empty
    directory of anything else is refused unless ``force``).  Returns the result dict (also result.json):
    status ("done" or "diverged"), the best parameters, the history.
    ``gradient`` replaces the batch gradient (z, batch) -> (value, terms, grad, n_bad) (tests)."""
    strategy = resolve_strategy(strategy or tu.base_cfg.run.strategy)
    resumed = claim_dir(out, force=force, digest_=tu.digest(), outputs=OUTPUTS)
    opt = _optimizer(tu)
    st = _State(tu, opt, os.path.join(out, "checkpoint.json"))
    if resumed and os.path.exists(st.path):
        st.resume(log)
    elif not resumed:
        atomic_write(os.path.join(out, "spec.yaml"), yaml.safe_dump({"digest": tu.digest(), **tu.resolved},
                                                                    sort_keys=False))
    pl = tu.plan()
    gradient = gradient or _batch_gradient(tu, strategy)
    status, bad_run = "done", 0
    t_start = time.perf_counter()
    for step in range(st.step, tu.steps):
        t0 = time.perf_counter()
        v, terms, g, n_bad = gradient(st.z, pl.batch(tu.batch, tu.seed, first=step * tu.batch))
        vals = {k: float(x) for k, x in tu.values(st.z).items()}
        rec = {"step": step, "objective": v, **{f"term_{k}": x for k, x in terms.items()}, "bad_rollouts": n_bad,
               "grad_norm": float(optax.tree.norm(g)) if g is not None else float("nan"),
               "s": time.perf_counter() - t0, **vals}
        st.history.append(rec)
        if g is None or not np.isfinite(rec["grad_norm"]):
            bad_run += 1
            log(f"step {step}: no finite gradient ({n_bad} of {tu.batch} rollouts non-finite); step skipped")
            if bad_run >= MAX_BAD_STEPS:
                status = "diverged"
                log(f"stopping: {bad_run} consecutive steps without a finite gradient (diverged); the last good "
                    f"parameters are kept")
                st.save(step + 1)
                break
            continue
        bad_run = 0
        if st.best is None or v < st.best["objective"]:
            st.best = {"step": step, "objective": v, "z": {k: float(x) for k, x in st.z.items()}, "values": vals}
        updates, st.opt_state = opt.update(g, st.opt_state, st.z)
        st.z = optax.apply_updates(st.z, updates)
        log(f"step {step + 1:3d}/{tu.steps}  objective {v:.5g}  |g| {rec['grad_norm']:.3g}  "
            + "  ".join(f"{k}={x:.4g}" for k, x in vals.items())
            + f"  ({rec['s']:.1f} s{', ' + str(n_bad) + ' bad rollouts skipped' if n_bad else ''})")
        if (step + 1) % tu.checkpoint_every == 0 or step + 1 == tu.steps:
            st.save(step + 1)
    return _write_result(tu, out, st, status, time.perf_counter() - t_start)


# ---------------------------------------------------------------------------------- held-out evaluation

def _search_points(tu: Tune, n_points: int, kind: str, rng) -> list[dict]:
    """z of n_points random draws in the box (uniform in each parameter's scale), or of a grid with
    ⌊n_points^(1/d)⌋ levels per parameter."""
    if kind == "random":
        return [{p.key: plan.as_float(p.z_of(v)) for p in tu.params for v in [
            float(np.exp(rng.uniform(np.log(p.low), np.log(p.high)))) if p.log else float(rng.uniform(p.low, p.high))]}
            for _ in range(n_points)]
    levels = max(1, int(np.floor(n_points ** (1.0 / len(tu.params)) + 1e-9)))
    axes = []
    for p in tu.params:  # interior levels: the box's centres of `levels` equal cells (σ⁻¹ of the edges is ±inf)
        u = (np.arange(levels) + 0.5) / levels
        axes.append([p.key, np.log(u) - np.log1p(-u)])
    return [{k: plan.as_float(z) for (k, _), z in zip(axes, combo)} for combo in itertools.product(*(a[1] for a in axes))]


def evaluate(tu: Tune, tuned_z: dict, *, strategy: str | None = None, log=print) -> list[dict]:
    """The objective of the base config, the tuned parameters, and the best of a random and of a grid search
    that simulate as many rollouts as the tuning did (steps × batch, on training scenarios), all on
    eval.rollouts held-out scenarios (eval.seed).  Returns one row per candidate."""
    strategy = resolve_strategy(strategy or tu.base_cfg.run.strategy)
    f = value_fn(tu)
    pl = tu.plan()
    cands = {"base config": tu.z0(), "tuned": {k: plan.as_float(v) for k, v in tuned_z.items()}}
    budget = tu.steps * tu.batch
    if tu.search:
        train = pl.batch(tu.batch, tu.seed)
        rng = np.random.default_rng(tu.seed)
        for kind in ("random", "grid"):
            pts = _search_points(tu, max(1, budget // tu.batch), kind, rng)
            scores = [float(np.nanmean(over_batch(f, z, train, strategy)[0])) for z in pts]
            i = int(np.nanargmin(scores))
            log(f"{kind} search: {len(pts)} points × {tu.batch} rollouts; best training objective {scores[i]:.5g}")
            cands[f"best of {kind} search ({len(pts)} points)"] = pts[i]
    held = pl.batch(tu.eval_rollouts, tu.eval_seed)
    rows = []
    for name, z in cands.items():
        v, terms = over_batch(f, z, held, strategy)
        s = mean_interval(v)
        rows.append({"candidate": name, "objective_mean": s.get("mean"), "objective_ci95": s.get("ci95"),
                     "nonfinite": int(np.sum(~np.isfinite(v))), **{f"term_{k}": float(np.nanmean(x)) for k, x in terms.items()},
                     **{k: float(x) for k, x in tu.values(z).items()}})
    return rows


