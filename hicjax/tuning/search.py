"""The baselines of ``hicjax tune``, at the gradient run's budget of simulated training env-steps and under the
same protocol (``hicjax.tuning.tune``: validation checkpoints spread over the budget; the candidate returned is the best
validated feasible one, the base config included, by ``selection.best_of``, the same rule as the gradient's):

  random      uniform draws in each parameter's box (in its own scale), each scored on training batch 0;
  grid        a grid over ``search.grid`` (the other parameters at their initial values), as many levels per
              parameter as fit the budget (``grid_levels``), at the centres of equal cells, on training batch 0;
  cmaes       CMA-ES (pycma: ask/tell, box bounds) in u = σ(z) ∈ (0, 1)^d, generation k on training batch k (common
              random numbers within a generation); the incumbent is the distribution mean;
  cmaes_grad  the same CMA-ES (the same library and seed) with gradient steps injected each generation
              (``search.hybrid``), the gradient estimate's rollouts counted in its budget.

Every method gets the gradient run's training rollouts, to within one of its generations (``plan_candidates``;
evaluation.json reports each method's env-steps).  Candidates are scored by their mean objective over ``batch``
rollouts.  Each method checkpoints the scores it has so far and replays them on resume (the draws are seeded;
a saved score whose candidate differs from the one drawn now is refused), so an interrupted search loses nothing.
"""

from __future__ import annotations

import itertools
import json
import os
import time
from typing import Callable

import numpy as np

from hicjax.core.helpers import atomic_write
from hicjax.cycle import plan
from hicjax.tuning.engines import batch_estimator, batch_values_many, rollouts_per_estimate
from hicjax.tuning.selection import Validator, best_of, better, events_text
from hicjax.tuning.tunespec import Tune, TuneError

METHODS = ("random", "grid", "cmaes")
HYBRID = "cmaes_grad"  # CMA-ES with the gradient step injected (search.hybrid in the spec)
INJECT_STEPS = (0.3, 1.0, 3.0)  # the injected steps' lengths in units of σ√d (the expected sample's)
_U_EPS = 1e-4  # u stays in [ε, 1 − ε]: z = logit(u) finite


def _z_of_u(tu: Tune, u) -> dict:
    u = np.clip(np.asarray(u, float), _U_EPS, 1 - _U_EPS)
    return {p.key: plan.as_float(np.log(x) - np.log1p(-x)) for p, x in zip(tu.params, u)}


def _u0(tu: Tune) -> np.ndarray:
    z0 = tu.z0()
    return np.array([1.0 / (1.0 + np.exp(-float(z0[p.key]))) for p in tu.params])


def population(tu: Tune) -> int:
    """CMA-ES's λ: the spec's search.population, or pycma's default 4 + ⌊3 ln d⌋."""
    return tu.population or 4 + int(3 * np.log(len(tu.params)))


def grid_levels(n: int, g: int) -> list[int]:
    """Levels per grid parameter whose product is the most candidates ≤ n, as even as possible: L = ⌊n^(1/g)⌋
    each, then L + 1 for as many parameters as still fit (30 candidates on two parameters: 5 × 6)."""
    L = max(1, int(np.floor(n ** (1.0 / g) + 1e-9)))
    levels = [L] * g
    for i in range(g):
        if int(np.prod(levels)) // L * (L + 1) <= n:
            levels[i] = L + 1
    return levels


def plan_candidates(tu: Tune, method: str, budget_rollouts: int) -> int:
    """How many candidates ``method`` scores for a budget of training rollouts: as many as the budget pays for and
    never more — random search and the grid (its points, then random draws to the budget) exactly, CMA-ES in the
    whole generations of λ that fit (rounded down: rounded to the nearest, CMA-ES trained on 55.3 M and the hybrid
    on 57.3 M env-steps against the others' 51.2 M), the hybrid's generations each also paying for its gradient
    estimate on one training batch; at least one generation."""
    per = max(1, budget_rollouts // tu.batch)
    if method in ("random", "grid"):
        return per
    lam = population(tu)
    if method == "cmaes":
        return max(1, per // lam) * lam
    if method == HYBRID:
        return max(1, budget_rollouts // (lam * tu.batch + rollouts_per_estimate(tu, tu.batch))) * lam
    raise ValueError(f"unknown search method {method!r}; one of {(*METHODS, HYBRID)}")


def _grid(tu: Tune, n: int) -> list[np.ndarray]:
    """n candidates: the grid's points over the grid parameters (the most ≤ n, ``grid_levels``; the others at the
    base config), then uniform draws of every parameter for the budget the grid leaves (18 points of 25 for 3
    parameters left a third of it unused)."""
    idx = [i for i, p in enumerate(tu.params) if p.key in tu.grid]
    axes = [(np.arange(L) + 0.5) / L for L in grid_levels(n, len(idx))]
    out = []
    for combo in itertools.product(*axes):
        u = _u0(tu)
        u[idx] = combo
        out.append(u)
    fill = np.random.default_rng([tu.seed, METHODS.index("grid"), 13]).uniform(size=(n - len(out), len(tu.params)))
    return out + list(fill)


class _Proposals:
    """The candidates of one method in the order they are scored (in u ∈ (0, 1)^d): uniform draws, the grid's
    points, or CMA-ES generations of λ (ask, then tell the generation's scores), and the incumbent: the best
    scored draw or point, or CMA-ES's mean.  Replaying the same scores gives the same candidates (resume)."""

    def __init__(self, tu: Tune, method: str, n: int, gradient: Callable | None = None):
        self.method, d = method, len(tu.params)
        self.n, self.block = n, n  # candidates, and candidates scored on one training batch
        if method in ("cmaes", HYBRID):
            import cma  # pycma, whose inject() is Hansen's (2011) injection of external solutions

            self.block = population(tu)
            # its own generator (pycma's default draws from numpy's global one, which searches run side by side,
            # as a contest's seeds are, would share in the order they ask)
            rng = np.random.default_rng([tu.seed + 1, 23])
            self.es = cma.CMAEvolutionStrategy(_u0(tu), 0.2, {"bounds": [_U_EPS, 1 - _U_EPS], "popsize": self.block,
                                                              "seed": np.nan, "verbose": -9,
                                                              "randn": lambda *shape: rng.standard_normal(shape)})
            self.gradient, self.generation = (gradient if method == HYBRID else None), 0
        self.points = _grid(tu, n) if method == "grid" else None
        rng = np.random.default_rng([tu.seed, METHODS.index("random"), 11])
        self.draws = rng.uniform(size=(self.n, d)) if method == "random" else None
        self.gen, self.told, self.best = [], [], None

    def candidate(self, i: int) -> np.ndarray:
        if self.method == "random":
            return self.draws[i]
        if self.method == "grid":
            return self.points[i]
        if not self.gen:
            steps = self._gradient_steps() if self.gradient is not None else []
            if steps:
                self.es.inject(steps, force=True)
            self.gen = self.es.ask()
        return self.gen[i % self.block]

    def _gradient_steps(self) -> list[np.ndarray]:
        """Up to three solutions (half the generation at most) along the Newton-like direction −C ∇f at the mean
        (C the search's covariance), of INJECT_STEPS × σ√d in its metric: a line search within one generation,
        which CMA-ES's own ranking then judges with the sampled candidates."""
        m, d = np.asarray(self.es.mean, float), len(self.es.mean)  # the mean in genotype, where inject works
        g = np.asarray(self.gradient(self.incumbent(), self.generation), float)  # at the point the mean stands for
        if not np.any(g):  # no finite estimate this generation: CMA-ES's own candidates alone
            return []
        C = np.asarray(self.es.sm.C)
        direction = -C @ g / np.sqrt(max(float(g @ C @ g), 1e-30))
        steps = INJECT_STEPS[:max(1, self.block // 2)]  # at most half the generation: the rest is CMA-ES's own
        return [np.clip(m + f * self.es.sigma * np.sqrt(d) * direction, _U_EPS, 1 - _U_EPS) for f in steps]

    def tell(self, u: np.ndarray, s: float) -> None:
        if self.method in ("cmaes", HYBRID):
            self.told.append((u, min(float(s), 1e30)))
            if len(self.told) == self.block:
                self.es.tell([x for x, _ in self.told], [v for _, v in self.told])
                self.gen, self.told, self.generation = [], [], self.generation + 1
        elif self.best is None or s < self.best[1]:
            self.best = (u, s)

    def incumbent(self) -> np.ndarray:
        """The best scored draw or point, or the point CMA-ES's mean stands for (its phenotype, inside the box:
        pycma's favourite solution)."""
        return np.asarray(self.es.result.xfavorite) if self.method in ("cmaes", HYBRID) else self.best[0]


def _load(path: str) -> dict:
    if not os.path.exists(path):
        return {"scores": [], "validations": []}
    with open(path) as fh:
        return json.load(fh)


def _scorer(tu: Tune, strategy: str, score: Callable | None) -> Callable:
    """(zs, batch) -> the mean training objective of each parameter set (a non-finite rollout counts as inf)."""
    if score is not None:
        return lambda zs, b: [score(z, b) for z in zs]
    mean_of = lambda v: float(np.nanmean(np.where(np.isfinite(v), v, np.inf)))
    return lambda zs, b: [mean_of(r[0]) for r in batch_values_many(tu, zs, b, strategy)]


def _injection(tu: Tune, pl, saved: dict, estimator: Callable) -> tuple[Callable, list]:
    """(gradient(u, generation) -> ∂F/∂u (d,) at the CMA-ES mean on that generation's training batch, the
    list of {"g", "rollouts"} per generation, resumed from ``saved``).  The tuning's estimator gives ∂F/∂z;
    u = σ(z) gives ∂F/∂u = ∂F/∂z / (u (1 − u))."""
    grads = list(saved.get("grads", []))

    def gradient(u, generation):
        if generation < len(grads):
            return np.array(grads[generation]["g"])
        u = np.clip(np.asarray(u, float), _U_EPS, 1 - _U_EPS)
        _, _, g, _, simulated, *_ = estimator(_z_of_u(tu, u), pl.batch(tu.batch, tu.seed, first=generation * tu.batch),
                                              generation)
        g_u = np.zeros(len(u)) if g is None else np.array([float(g[p.key]) for p in tu.params]) / (u * (1 - u))
        grads.append({"g": g_u.tolist(), "rollouts": int(simulated)})
        return g_u

    return gradient, grads


def run(tu: Tune, method: str, out: str, *, budget_rollouts: int, checkpoints: int, base_validation: dict,
        strategy: str, log=print, score: Callable | None = None, values: Callable | None = None,
        estimator: Callable | None = None) -> dict:
    """One baseline at ``budget_rollouts`` training rollouts (``plan_candidates``); its incumbent validated
    ``checkpoints`` times, evenly over the budget; its best (``selection.best_of``: among the base config's
    validation and its own, the lowest feasible objective).  ``score`` (z, batch) -> mean training objective,
    ``values`` (the validation's per-rollout evaluation) and ``estimator`` (the hybrid's gradient, as
    ``engines.batch_estimator``) replace the simulation (tests).  The hybrid's gradient rollouts count in its
    env-steps.  Writes and resumes out/search-METHOD.json."""
    if method not in (*METHODS, HYBRID):
        raise ValueError(f"unknown search method {method!r}; one of {(*METHODS, HYBRID)}")
    pl, score_many, validator = tu.plan(), _scorer(tu, strategy, score), Validator(tu, strategy, values)
    steps, path = pl.spec.steps, os.path.join(out, f"search-{method}.json")
    saved = _load(path)
    scores, validations = list(saved["scores"]), list(saved["validations"])
    t0, wall_before = time.perf_counter(), saved.get("wall_s", 0.0)  # [s] summed over the runs that resumed it
    wall = lambda: wall_before + time.perf_counter() - t0
    gradient, grads = _injection(tu, pl, saved, estimator or batch_estimator(tu, strategy)) if method == HYBRID \
        else (None, [])
    env_steps = lambda done: (done * tu.batch + sum(g["rollouts"] for g in grads)) * steps
    prop = _Proposals(tu, method, plan_candidates(tu, method, budget_rollouts), gradient)
    n, every, ahead = prop.n, max(1, int(np.ceil(prop.n / checkpoints))), {}
    log(f"{method} search: {n} candidates × {tu.batch} rollouts for a budget of {budget_rollouts:,} training "
        f"rollouts{f', resuming at {len(scores)}' if scores else ''}")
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
            if not np.allclose(scores[i]["u"], u, rtol=0.0, atol=1e-9):
                raise TuneError(f"{path}: saved score {i} is of another candidate than this spec draws (written by "
                                "another spec or hicjax version); rerun with --force")
            s = scores[i]["score"]
        prop.tell(u, s)
        done = i + 1
        if (done % every == 0 or done == n) and len(validations) < (done + every - 1) // every:
            z = _z_of_u(tu, prop.incumbent())
            r = {"candidates": done, "env_steps": env_steps(done), **validator(z),
                 "z": {k: float(v) for k, v in z.items()}, "values": {k: float(v) for k, v in tu.values(z).items()}}
            validations.append(r)
            dirty = True
            log(f"  {method}: {done}/{n} candidates, validation {r['objective']:.5g} (events {events_text(r)})"
                f"{'  ← better than the base' if better(r, base_validation, base_validation) else ''}")
        if dirty:  # each new score or validation is saved at once: an interruption loses nothing
            atomic_write(path, json.dumps({"scores": scores, "validations": validations, "grads": grads,
                                           "wall_s": wall()}, indent=1))
    result = {"method": method, "candidates": n, "env_steps": env_steps(n),
              "best": best_of(validations, base_validation), "validations": validations, "wall_s": wall()}
    atomic_write(path, json.dumps({"scores": scores, "validations": validations, "grads": grads,
                                   "wall_s": result["wall_s"], "result": result}, indent=1))
    return result
