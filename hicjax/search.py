"""The baselines of ``hicjax tune``, at the gradient run's budget of simulated training env-steps and under the
same protocol (``hicjax.tune``: validation checkpoints spread over the budget, the best validated feasible
incumbent returned):

  random  uniform draws in each parameter's box (in its own scale), each scored on training batch 0;
  grid    a grid over ``search.grid`` (the other parameters at their initial values), ⌊N^(1/g)⌋ levels at the
          centres of equal cells, on training batch 0;
  cmaes   CMA-ES (the ``cmaes`` package: ask/tell, box bounds, numpy) in u = σ(z) ∈ (0, 1)^d, generation k on
          training batch k (common random numbers within a generation); the incumbent is the distribution mean.

Candidates are scored by their mean objective over ``batch`` rollouts.  Each method checkpoints the scores it
has so far and replays them on resume (the draws are seeded), so an interrupted search loses nothing.
"""

from __future__ import annotations

import itertools
import json
import os
import time
from typing import Callable

import numpy as np

from hicjax import plan
from hicjax.helpers import atomic_write
from hicjax.objective import Tune, batch_values_many
from hicjax.tune import Validator, better, events_text

METHODS = ("random", "grid", "cmaes")
_U_EPS = 1e-4  # u stays in [ε, 1 − ε]: z = logit(u) finite


def _z_of_u(tu: Tune, u) -> dict:
    u = np.clip(np.asarray(u, float), _U_EPS, 1 - _U_EPS)
    return {p.key: plan.as_float(np.log(x) - np.log1p(-x)) for p, x in zip(tu.params, u)}


def _u0(tu: Tune) -> np.ndarray:
    z0 = tu.z0()
    return np.array([1.0 / (1.0 + np.exp(-float(z0[p.key]))) for p in tu.params])


def _grid(tu: Tune, n: int) -> list[np.ndarray]:
    idx = [i for i, p in enumerate(tu.params) if p.key in tu.grid]
    levels = max(1, int(np.floor(n ** (1.0 / len(idx)) + 1e-9)))
    cells = (np.arange(levels) + 0.5) / levels
    out = []
    for combo in itertools.product(cells, repeat=len(idx)):
        u = _u0(tu)
        u[idx] = combo
        out.append(u)
    return out


def run(tu: Tune, method: str, out: str, *, budget_rollouts: int, checkpoints: int, base_validation: dict,
        strategy: str, log=print, score: Callable | None = None, values: Callable | None = None) -> dict:
    """One baseline at ``budget_rollouts`` training rollouts; its incumbent validated ``checkpoints`` times,
    evenly over the budget.  ``score`` (z, batch) -> mean training objective and ``values`` (the validation's
    per-rollout evaluation) replace the simulation (tests).  Writes and resumes out/search-METHOD.json."""
    if method not in METHODS:
        raise ValueError(f"unknown search method {method!r}; one of {METHODS}")
    pl = tu.plan()
    steps_per_rollout = pl.spec.steps
    mean_of = lambda v: float(np.nanmean(np.where(np.isfinite(v), v, np.inf)))
    if score is None:
        score_many = lambda zs, b: [mean_of(r[0]) for r in batch_values_many(tu, zs, b, strategy)]
    else:
        score_many = lambda zs, b: [score(z, b) for z in zs]
    validator = Validator(tu, strategy, values)
    n = max(1, budget_rollouts // tu.batch)
    path = os.path.join(out, f"search-{method}.json")
    saved = {"scores": [], "validations": []}
    if os.path.exists(path):
        with open(path) as fh:
            saved = json.load(fh)
    scores, validations = list(saved["scores"]), list(saved["validations"])
    t0, wall_before = time.perf_counter(), saved.get("wall_s", 0.0)  # [s] summed over the runs that resumed it
    wall = lambda: wall_before + time.perf_counter() - t0
    d = len(tu.params)
    rng = np.random.default_rng([tu.seed, METHODS.index(method), 11])
    if method == "cmaes":
        import cmaes

        lam = tu.population or 4 + int(3 * np.log(d))
        es = cmaes.CMA(mean=_u0(tu), sigma=0.2, bounds=np.array([[_U_EPS, 1 - _U_EPS]] * d),
                       population_size=lam, seed=tu.seed)
        n = max(lam, n - n % lam)
    grid = _grid(tu, n) if method == "grid" else None
    if grid is not None:
        n = len(grid)
    every = max(1, int(np.ceil(n / checkpoints)))
    best, incumbent, gen, ahead = None, None, [], {}
    draws = rng.uniform(size=(n, d)) if method == "random" else None
    candidate = lambda j: draws[j] if method == "random" else grid[j] if method == "grid" else gen[j % lam]
    for r in validations:
        if better(r, best, base_validation):
            best = r
    log(f"{method} search: {n} candidates × {tu.batch} rollouts ({n * tu.batch * steps_per_rollout:,} training "
        f"env-steps){f', resuming at {len(scores)}' if scores else ''}")
    for i in range(n):
        if method == "cmaes" and not gen:
            gen = [es.ask() for _ in range(lam)]
            told = []
        u = candidate(i)
        batch_index = i // lam if method == "cmaes" else 0
        dirty = i >= len(scores)
        if not dirty:
            s = scores[i]["score"]
        else:
            if i not in ahead:  # score the candidates known now (the rest of a CMA-ES generation) together
                last = (i // lam + 1) * lam if method == "cmaes" else n
                js = list(range(i, min(last, i + tu.group_for(last - i))))
                b = pl.batch(tu.batch, tu.seed, first=batch_index * tu.batch)
                ahead.update(zip(js, score_many([_z_of_u(tu, candidate(j)) for j in js], b)))
            s = ahead.pop(i)
            scores.append({"u": [float(x) for x in u], "score": float(s) if np.isfinite(s) else float("inf")})
        if method == "cmaes":
            told.append((u, min(float(s), 1e30)))
            if len(told) == lam:
                es.tell(told)
                gen = []
            incumbent = es.mean
        elif incumbent is None or s < incumbent[1]:
            incumbent = (u, s)
        done = i + 1
        if done % every == 0 or done == n:
            if len(validations) < (done + every - 1) // every:
                u_inc = incumbent if method == "cmaes" else incumbent[0]
                z = _z_of_u(tu, u_inc)
                r = {"candidates": done, "env_steps": done * tu.batch * steps_per_rollout, **validator(z),
                     "z": {k: float(v) for k, v in z.items()},
                     "values": {k: float(v) for k, v in tu.values(z).items()}}
                validations.append(r)
                dirty = True
                if better(r, best, base_validation):
                    best = r
                log(f"  {method}: {done}/{n} candidates, validation {r['objective']:.5g} (events {events_text(r)})")
        if dirty:  # each new score or validation is saved at once: an interruption loses nothing
            atomic_write(path, json.dumps({"scores": scores, "validations": validations, "wall_s": wall()}, indent=1))
    result = {"method": method, "candidates": n, "env_steps": n * tu.batch * steps_per_rollout, "best": best,
              "validations": validations, "wall_s": wall()}
    atomic_write(path, json.dumps({"scores": scores, "validations": validations, "wall_s": result["wall_s"],
                                   "result": result}, indent=1))
    return result
