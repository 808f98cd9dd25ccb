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
from hicjax.engines import batch_values_many
from hicjax.tunespec import Tune
from hicjax.selection import Validator, better, events_text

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


class _Proposals:
    """The candidates of one method in the order they are scored (in u ∈ (0, 1)^d): uniform draws, the grid's
    points, or CMA-ES generations of λ (ask, then tell the generation's scores), and the incumbent: the best
    scored draw or point, or CMA-ES's mean.  Replaying the same scores gives the same candidates (resume)."""

    def __init__(self, tu: Tune, method: str, n: int):
        self.method, d = method, len(tu.params)
        self.block = n  # candidates scored on one training batch
        if method == "cmaes":
            import cmaes

            self.block = tu.population or 4 + int(3 * np.log(d))
            self.es = cmaes.CMA(mean=_u0(tu), sigma=0.2, bounds=np.array([[_U_EPS, 1 - _U_EPS]] * d),
                                population_size=self.block, seed=tu.seed)
            n = max(self.block, n - n % self.block)
        self.points = _grid(tu, n) if method == "grid" else None
        self.n = len(self.points) if method == "grid" else n
        if method == "grid":
            self.block = self.n
        rng = np.random.default_rng([tu.seed, METHODS.index(method), 11])
        self.draws = rng.uniform(size=(self.n, d)) if method == "random" else None
        self.gen, self.told, self.best = [], [], None

    def candidate(self, i: int) -> np.ndarray:
        if self.method == "random":
            return self.draws[i]
        if self.method == "grid":
            return self.points[i]
        if not self.gen:
            self.gen = [self.es.ask() for _ in range(self.block)]
        return self.gen[i % self.block]

    def tell(self, u: np.ndarray, s: float) -> None:
        if self.method == "cmaes":
            self.told.append((u, min(float(s), 1e30)))
            if len(self.told) == self.block:
                self.es.tell(self.told)
                self.gen, self.told = [], []
        elif self.best is None or s < self.best[1]:
            self.best = (u, s)

    def incumbent(self) -> np.ndarray:
        return self.es.mean if self.method == "cmaes" else self.best[0]


def _load(path: str) -> dict:
    if not os.path.exists(path):
        return {"scores": [], "validations": []}
    with open(path) as fh:
        return json.load(fh)


def run(tu: Tune, method: str, out: str, *, budget_rollouts: int, checkpoints: int, base_validation: dict,
        strategy: str, log=print, score: Callable | None = None, values: Callable | None = None) -> dict:
    """One baseline at ``budget_rollouts`` training rollouts; its incumbent validated ``checkpoints`` times,
    evenly over the budget.  ``score`` (z, batch) -> mean training objective and ``values`` (the validation's
    per-rollout evaluation) replace the simulation (tests).  Writes and resumes out/search-METHOD.json."""
    if method not in METHODS:
        raise ValueError(f"unknown search method {method!r}; one of {METHODS}")
    pl = tu.plan()
    steps = pl.spec.steps
    mean_of = lambda v: float(np.nanmean(np.where(np.isfinite(v), v, np.inf)))
    if score is None:
        score_many = lambda zs, b: [mean_of(r[0]) for r in batch_values_many(tu, zs, b, strategy)]
    else:
        score_many = lambda zs, b: [score(z, b) for z in zs]
    validator = Validator(tu, strategy, values)
    path = os.path.join(out, f"search-{method}.json")
    saved = _load(path)
    scores, validations = list(saved["scores"]), list(saved["validations"])
    t0, wall_before = time.perf_counter(), saved.get("wall_s", 0.0)  # [s] summed over the runs that resumed it
    wall = lambda: wall_before + time.perf_counter() - t0
    prop = _Proposals(tu, method, max(1, budget_rollouts // tu.batch))
    n, every, best, ahead = prop.n, max(1, int(np.ceil(prop.n / checkpoints))), None, {}
    for r in validations:
        if better(r, best, base_validation):
            best = r
    log(f"{method} search: {n} candidates × {tu.batch} rollouts ({n * tu.batch * steps:,} training "
        f"env-steps){f', resuming at {len(scores)}' if scores else ''}")
    for i in range(n):
        u = prop.candidate(i)
        dirty = i >= len(scores)
        if dirty:
            if i not in ahead:  # score the candidates known now (the rest of a CMA-ES generation) together
                last = (i // prop.block + 1) * prop.block
                js = list(range(i, min(last, i + tu.group_for(last - i))))
                b = pl.batch(tu.batch, tu.seed, first=(i // prop.block) * tu.batch)
                ahead.update(zip(js, score_many([_z_of_u(tu, prop.candidate(j)) for j in js], b)))
            s = ahead.pop(i)
            scores.append({"u": [float(x) for x in u], "score": float(s) if np.isfinite(s) else float("inf")})
        else:
            s = scores[i]["score"]
        prop.tell(u, s)
        done = i + 1
        if (done % every == 0 or done == n) and len(validations) < (done + every - 1) // every:
            z = _z_of_u(tu, prop.incumbent())
            r = {"candidates": done, "env_steps": done * tu.batch * steps, **validator(z),
                 "z": {k: float(v) for k, v in z.items()}, "values": {k: float(v) for k, v in tu.values(z).items()}}
            validations.append(r)
            dirty = True
            if better(r, best, base_validation):
                best = r
            log(f"  {method}: {done}/{n} candidates, validation {r['objective']:.5g} (events {events_text(r)})")
        if dirty:  # each new score or validation is saved at once: an interruption loses nothing
            atomic_write(path, json.dumps({"scores": scores, "validations": validations, "wall_s": wall()}, indent=1))
    result = {"method": method, "candidates": n, "env_steps": n * tu.batch * steps, "best": best,
              "validations": validations, "wall_s": wall()}
    atomic_write(path, json.dumps({"scores": scores, "validations": validations, "wall_s": result["wall_s"],
                                   "result": result}, indent=1))
    return result
