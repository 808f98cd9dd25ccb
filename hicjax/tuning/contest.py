"""``hicjax contest SPEC …``: does tuning through the differentiable simulator beat black-box search?  Per problem (a
tuning spec with a ``contest`` section), from its start point (``params.init``):

1. **The gate.**  The start point against ``gate.draws`` uniform draws in the box on ``gate.rollouts`` scenarios
   (gate.seed), paired; the problem goes on only where the best draw's gain is at least ``gate.ratio`` times its
   paired 95 % half-width.  The best draw is picked on those same scenarios (a screen for headroom, biased upward
   by the pick), so its gain is measured again on gate.seed + 1's scenarios beside it (``confirm``).
2. **Methods × seeds at fair budgets.**  The black-box methods (random, cmaes at pycma's default population,
   cmaes_grad: CMA-ES with gradient steps injected) get ``budget`` B training env-steps each, the gradient methods
   (pathwise: the switch-only thresholds zeroth-order; alpha: the α-blend) B × ``gradient_share``.  Seed k of every
   method trains on replicate k's stream (tunespec.load), the same for every method; every method-seed's rollouts
   of one round go in one batched call (per-rollout parameters, ``engines.grouped_estimator``, ``over_pairs``), one
   compile per problem.  Validation and evaluation rollouts are measurements and count in no budget.
3. **Three fixed, disjoint scenario sets** shared by every method: ``curve`` (each incumbent at B/4, B/2, 3B/4, B),
   ``target`` (T = the median over seeds of the better black-box method's objective at B; each gradient seed
   reaches T or not by its budget) and the spec's ``eval`` set, held out: the gradient methods at their budget
   against the better black-box method at B, per scenario averaged over seeds, paired.
4. **The answer** (contest.json, contest.md, curves.png): the learning curves, the seeds that reach T, the held-out
   paired difference (Holm-corrected over the gradient methods here and over problems in ``summarize``), the
   hard-limit events pooled over seeds (McNemar), wall-clock time beside env-steps.

The incumbent a method answers with at a budget: the gradient's iterate, random search's best-scored draw, CMA-ES's
mean.  Everything is checkpointed after each round (state.json): rerunning resumes.
"""

from __future__ import annotations

import json
import os
import time
from typing import Callable

import numpy as np
import yaml

from hicjax.core.helpers import atomic_write, claim_dir, digest, read_yaml, suggest
from hicjax.cycle.batch import resolve_strategy
from hicjax.study.statistics import holm, paired, paired_events
from hicjax.tuning import engines, search, tunespec
from hicjax.tuning.rounds import BLACK_BOX, GRADIENT, METHODS, Runner
from hicjax.tuning.objective import EVENTS
from hicjax.tuning.tunespec import TuneError, _num

CONTEST_KEYS = ("budget", "gradient_share", "seeds", "methods", "black_box_batch", "gate", "curve", "target")
OUTPUTS = ("state.json", "gate.json", "gate.md", "contest.json", "contest.md", "curves.png")


def _set(c: dict, key: str, default_rollouts: int, default_seed: int, extra=()) -> dict:
    s = c.get(key, {})
    allowed = ("rollouts", "seed", *extra)
    if not isinstance(s, dict) or set(s) - set(allowed):
        raise TuneError(f"contest.{key}: expected a mapping with keys {list(allowed)}, got {s!r}")
    return {"rollouts": _num(s, "rollouts", default_rollouts, kind=int, minimum=1, where=f"contest.{key}"),
            "seed": _num(s, "seed", default_seed, kind=int, minimum=0, where=f"contest.{key}"), **{k: s[k] for k in extra if k in s}}


class Contest:
    """A tuning spec's contest section, resolved and checked before anything compiles::

        contest:
          budget: 4.0e6          # B [env-steps]: each black-box method-seed's training budget
          gradient_share: 0.5    # the gradient methods stop at B × this (0 < share <= 1)
          seeds: 4               # per method (>= 2)
          methods: [pathwise, alpha, random, cmaes, cmaes_grad]
          black_box_batch: 16    # scenarios per black-box evaluation (default: the spec's batch, the gradient's)
          gate: {draws: 64, rollouts: 256, seed: 3000, ratio: 5.0}
          curve: {rollouts: 256, seed: 4000}
          target: {rollouts: 256, seed: 5000}
    """

    def __init__(self, path: str, overrides: dict | None = None, gate_size: tuple[int, int] | None = None):
        """``gate_size`` (draws, scenarios) replaces the spec's gate size (a gate sized for a CPU)."""
        spec = read_yaml(path, "tuning spec", TuneError)
        c = spec.get("contest") if isinstance(spec, dict) else None
        if not isinstance(c, dict):
            raise TuneError(f"{path}: a contest needs a 'contest' section in the tuning spec (budget, seeds, ...: "
                            "hicjax/tuning/contest.py)")
        for k in c:
            if k not in CONTEST_KEYS:
                raise TuneError(f"contest: unknown key {k!r}; {suggest(k, CONTEST_KEYS, 2)}")
        self.path, self.name = path, os.path.splitext(os.path.basename(path))[0]
        self.budget = _num(c, "budget", None, positive=True, where="contest")  # [env-steps]
        self.share = _num(c, "gradient_share", 0.5, positive=True, maximum=1.0, where="contest")
        self.n_seeds = _num(c, "seeds", 4, kind=int, where="contest")
        if self.n_seeds < 2:
            raise TuneError(f"contest.seeds: a contest compares methods over seeds and needs at least 2, got "
                            f"{self.n_seeds}")
        self.methods = c.get("methods", list(METHODS))
        if not isinstance(self.methods, list) or not self.methods or len(set(self.methods)) < len(self.methods):
            raise TuneError(f"contest.methods: expected a list of distinct methods of {list(METHODS)}, got "
                            f"{self.methods!r}")
        for m in self.methods:
            if m not in METHODS:
                raise TuneError(f"contest.methods: unknown method {m!r}; {suggest(m, METHODS, 2)}")
        self.gradient = [m for m in self.methods if m in GRADIENT]
        self.black_box = [m for m in self.methods if m in BLACK_BOX]
        if not self.gradient or not self.black_box:
            raise TuneError(f"contest.methods: a contest needs a gradient method ({list(GRADIENT)}) and a black-box "
                            f"one ({list(BLACK_BOX)}), got {self.methods}")
        g = c.get("gate", {})
        if not isinstance(g, dict) or set(g) - {"draws", "rollouts", "seed", "ratio"}:
            raise TuneError(f"contest.gate: expected a mapping with keys ['draws', 'rollouts', 'seed', 'ratio'], got "
                            f"{g!r}")
        self.gate = {"draws": _num(g, "draws", 64, kind=int, minimum=1, where="contest.gate"),
                     **_set({"gate": {k: g[k] for k in g if k in ("rollouts", "seed")}}, "gate", 256, 3000),
                     "ratio": _num(g, "ratio", 5.0, positive=True, where="contest.gate")}
        if gate_size is not None:
            if len(gate_size) != 2 or min(gate_size) < 2:
                raise TuneError(f"the gate's size: expected DRAWS SCENARIOS, each at least 2, got {list(gate_size)}")
            self.gate.update(draws=int(gate_size[0]), rollouts=int(gate_size[1]))
        self.curve = _set(c, "curve", 256, 4000)
        self.target = _set(c, "target", 256, 5000)
        # the problem at each seed: replicate k's training stream, every method's estimator and batch
        self.tu = tunespec.load(path, overrides)
        self.bb_batch = _num(c, "black_box_batch", self.tu.batch, kind=int, minimum=1, where="contest")
        self.tus = {(m, k): tunespec.load(path, overrides, replicate=k, **(
            {"estimator": GRADIENT[m]} if m in GRADIENT else {"estimator": GRADIENT["pathwise"],
                                                              "batch": self.bb_batch}))
            for m in self.methods for k in range(self.n_seeds)}
        self.held = {"rollouts": self.tu.eval_rollouts, "seed": self.tu.eval_seed}
        self._check_seeds()
        self.steps_per_rollout = self.tu.rollout_steps()
        self._plan_budgets()

    def _check_seeds(self) -> None:
        train = {self.tus[(self.methods[0], k)].seed for k in range(self.n_seeds)}
        sets = {"gate.seed": self.gate["seed"], "gate.seed + 1 (the confirmation)": self.gate["seed"] + 1,
                "curve.seed": self.curve["seed"], "target.seed": self.target["seed"], "eval.seed": self.held["seed"]}
        seen = {}
        for name, s in sets.items():
            if s in train:
                raise TuneError(f"contest: {name} {s} is a training seed ({sorted(train)}: seed + k × "
                                f"{tunespec.REPLICATE_STRIDE}); the scenario sets must be disjoint from training")
            if s in seen:
                raise TuneError(f"contest: {name} and {seen[s]} are both {s}; the scenario sets must be disjoint")
            seen[s] = name

    def _plan_budgets(self) -> None:
        """Each method's work within its budget: the gradient's steps, the black-box methods' candidates
        (search.plan_candidates), refused when the budget pays for less than one step or one generation."""
        rollouts = int(self.budget // self.steps_per_rollout)  # B in rollouts
        self.grad_steps, self.candidates = {}, {}
        for m in self.gradient:
            tu = self.tus[(m, 0)]
            per = engines.rollouts_per_estimate(tu, tu.batch) * self.steps_per_rollout
            self.grad_steps[m] = int(self.budget * self.share // per)
            if self.grad_steps[m] < 1:
                raise TuneError(f"contest.budget: {m}'s share {self.budget * self.share:,.0f} env-steps pays for no "
                                f"gradient step ({per:,} env-steps each: batch × (1 + zeroth-order rollouts) × "
                                f"{self.steps_per_rollout} steps); raise the budget or lower batch")
        lam = search.population(self.tu)
        for m in self.black_box:
            need = self.bb_batch * (lam if m != "random" else 1)
            if rollouts < need:
                raise TuneError(f"contest.budget: {self.budget:,.0f} env-steps ({rollouts} rollouts) pays for less "
                                f"than one {'generation' if m != 'random' else 'candidate'} of {m} ({need} rollouts)")
            self.candidates[m] = search.plan_candidates(self.tus[(m, 0)], m, rollouts)
        self.lam = lam

    def budget_of(self, m: str) -> float:
        """[env-steps] method m's training budget per seed."""
        return self.budget * (self.share if m in GRADIENT else 1.0)

    def resolved(self) -> dict:
        return {"spec": self.tu.resolved, "budget": self.budget, "gradient_share": self.share, "seeds": self.n_seeds,
                "methods": self.methods, "black_box_batch": self.bb_batch, "gate": self.gate, "curve": self.curve, "target": self.target,
                "held_out": self.held, "gradient_steps": self.grad_steps, "candidates": self.candidates}


# ------------------------------------------------------------------------------------------------- the gate

def run_gate(c: Contest, strategy: str, values: Callable | None = None, log=print) -> dict:
    """The start point against c.gate['draws'] uniform draws in the box, paired on the gate's scenarios; the best
    draw's gain (start − draw, > 0: the draw is better) against its paired 95 % half-width, and the same pair
    again on the confirmation scenarios.  ``values`` (zs, batch) -> [(n,) objectives] replaces the simulation."""
    tu, g = c.tu, c.gate
    pl = tu.plan()
    group = tu.group_for(g["draws"] + 1, g["rollouts"])  # the confirmation's pair in the same compiled shape
    score = values or (lambda zs, b: [r[0] for r in engines.over_candidates(engines.value_fn(tu), zs, b, strategy,
                                                                            group)])
    rng = np.random.default_rng([g["seed"], 17])
    us = rng.uniform(size=(g["draws"], len(tu.params)))
    z0 = {k: float(v) for k, v in tu.z0().items()}
    zs = [z0] + [{k: float(v) for k, v in search._z_of_u(tu, u).items()} for u in us]
    t0 = time.perf_counter()
    v = score(zs, pl.batch(g["rollouts"], g["seed"]))
    rows = []
    for i, (u, vi) in enumerate(zip(us, v[1:])):
        d = paired(vi, v[0])  # start − draw: the draw's gain
        half = 0.5 * (d["ci95"][1] - d["ci95"][0]) if "ci95" in d else float("nan")
        rows.append({"draw": i, "gain": d.get("mean", float("nan")), "half_width": half, "n": d["n"],
                     "objective": float(np.nanmean(vi)), **{k: float(x) for k, x in tu.values(zs[i + 1]).items()}})
    best = max(rows, key=lambda r: r["gain"] if np.isfinite(r["gain"]) else -np.inf)
    vc = score([z0, zs[best["draw"] + 1]], pl.batch(g["rollouts"], g["seed"] + 1))
    dc = paired(vc[1], vc[0])
    confirm = {"gain": dc.get("mean"), "half_width": 0.5 * (dc["ci95"][1] - dc["ci95"][0]) if "ci95" in dc else None,
               "n": dc["n"]}
    # the gain in half-widths (a gain with no spread at all, identical pairs, is infinitely many)
    best["half_widths"] = (best["gain"] / best["half_width"] if best["half_width"] > 0
                           else float(np.sign(best["gain"]) * np.inf) if best["gain"] else 0.0)
    passed = bool(best["gain"] > 0 and best["half_widths"] >= g["ratio"])
    out = {"problem": c.name, "passed": passed, "ratio": g["ratio"], "draws": g["draws"], "rollouts": g["rollouts"],
           "seed": g["seed"], "start_objective": float(np.nanmean(v[0])), "best": best, "confirm": confirm,
           "start": {k: float(x) for k, x in tu.values(z0).items()}, "rows": rows, "wall_s": time.perf_counter() - t0,
           "env_steps": (len(zs) * g["rollouts"] + 2 * g["rollouts"]) * c.steps_per_rollout}
    log(f"gate {c.name}: start {out['start_objective']:.4g}; best of {g['draws']} draws gains {best['gain']:.4g} ± "
        f"{best['half_width']:.3g} (95 %, n {best['n']}): {best['half_widths']:.2f} half-widths, "
        f"{'passes' if passed else 'fails'} (≥ {g['ratio']:g}); on fresh scenarios {confirm['gain']:.4g} ± "
        f"{confirm['half_width'] or float('nan'):.3g}")
    return out


def gate_markdown(gate: dict) -> str:
    b, cf = gate["best"], gate["confirm"]
    hw = lambda x: "nan" if x is None else f"{x:.3g}"
    return (f"| problem | start objective | best draw's gain ± 95 % half-width | half-widths | gate (≥ {gate['ratio']:g}) "
            f"| on fresh scenarios |\n|---|---|---|---|---|---|\n"
            f"| {gate['problem']} | {gate['start_objective']:.4g} | {b['gain']:.4g} ± {b['half_width']:.3g} | "
            f"{b['half_widths']:.2f} | {'passes' if gate['passed'] else 'fails'} | "
            f"{cf['gain']:.4g} ± {hw(cf['half_width'])} |\n\n{gate['draws']} uniform draws in the box against the "
            f"start point on the same {gate['rollouts']} scenarios (seed {gate['seed']}), paired; the fresh scenarios "
            f"are seed {gate['seed'] + 1}'s.\n")


# --------------------------------------------------------------------------------------------- the answer

def _score_sets(c: Contest, inc: dict, strategy: str, values: Callable | None, log) -> dict:
    """Every incumbent on the curve set, the black-box finals and the gradient's checkpoints on the target set,
    the finals on the held-out set: {set: {candidate name: (values (n,), aux)}}."""
    tu, pl = c.tu, c.tu.plan()
    score = values or (lambda zs, b: engines.batch_values_many(tu, zs, b, strategy))
    z0 = {k: float(v) for k, v in tu.z0().items()}
    cand = lambda m, k, j: inc[m][k][j][1]
    curve = {"start": z0, **{f"{m}/{k}/{j}": cand(m, k, j) for m in c.methods for k in range(c.n_seeds)
                             for j in range(len(inc[m][k]))}}
    target = {**{f"{m}/{k}/{len(inc[m][k]) - 1}": cand(m, k, -1) for m in c.black_box for k in range(c.n_seeds)},
              **{f"{m}/{k}/{j}": cand(m, k, j) for m in c.gradient for k in range(c.n_seeds)
                 for j in range(len(inc[m][k]))}}
    held = {"start": z0, **{f"{m}/{k}": cand(m, k, -1) for m in c.methods for k in range(c.n_seeds)}}
    out = {}
    for name, cands, s in (("curve", curve, c.curve), ("target", target, c.target), ("held_out", held, c.held)):
        t0 = time.perf_counter()
        res = score(list(cands.values()), pl.batch(s["rollouts"], s["seed"]))
        out[name] = {n: (np.asarray(r[0], float), {e: np.asarray(r[1][e]) for e in EVENTS if e in r[1]})
                     for n, r in zip(cands, res)}
        log(f"  {name} set: {len(cands)} candidates × {s['rollouts']} scenarios in {time.perf_counter() - t0:.1f} s")
    return out


def answer(c: Contest, inc: dict, scored: dict, state: dict) -> dict:
    """The contest's tables from the scored sets (``_score_sets``): curves, T, the seeds reaching it, the
    held-out comparisons (Holm over the gradient methods), events pooled over seeds (McNemar)."""
    mean = lambda v: float(np.nanmean(np.where(np.isfinite(v), v, np.nan)))
    curves = {m: [[{"env_steps": int(inc[m][k][j][0]), "objective": mean(scored["curve"][f"{m}/{k}/{j}"][0])}
                   for j in range(len(inc[m][k]))] for k in range(c.n_seeds)] for m in c.methods}
    final_t = {m: [mean(scored["target"][f"{m}/{k}/{len(inc[m][k]) - 1}"][0]) for k in range(c.n_seeds)]
               for m in c.black_box}
    best_bb = min(c.black_box, key=lambda m: np.median(final_t[m]))
    T = float(np.median(final_t[best_bb]))
    reach = {m: [bool(any(mean(scored["target"][f"{m}/{k}/{j}"][0]) <= T for j in range(len(inc[m][k]))))
                 for k in range(c.n_seeds)] for m in c.gradient}
    held = scored["held_out"]
    seed_mean = lambda m: np.nanmean(np.stack([held[f"{m}/{k}"][0] for k in range(c.n_seeds)]), axis=0)
    start = held["start"][0]
    comparisons = []
    for m in c.gradient:
        d = paired(seed_mean(best_bb), seed_mean(m))  # gradient − black-box: < 0, the gradient is better
        per_seed = [mean(held[f"{m}/{k}"][0] - held[f"{best_bb}/{k}"][0]) for k in range(c.n_seeds)]
        ev = {e: paired_events(np.concatenate([held[f"{best_bb}/{k}"][1][e] for k in range(c.n_seeds)]),
                               np.concatenate([held[f"{m}/{k}"][1][e] for k in range(c.n_seeds)]))
              for e in EVENTS if e in held["start"][1]}
        comparisons.append({"problem": c.name, "gradient": m, "black_box": best_bb, "n": d.get("n", 0),
                            "diff_mean": d.get("mean"), "diff_ci95": d.get("ci95"), "p": d.get("p"),
                            "per_seed": per_seed, "events": ev})
    adj = holm([r["p"] if r["p"] is not None else np.nan for r in comparisons])
    for r, a in zip(comparisons, adj):
        r["p_holm"] = None if np.isnan(a) else float(a)
    gains = {m: paired(start, seed_mean(m)) for m in c.methods}
    env = {m: [state["grad"][f"{m}/{k}"]["env_steps"] if m in GRADIENT else
               state["bb"][f"{m}/{k}"]["records"][-1]["env_steps"] for k in range(c.n_seeds)] for m in c.methods}
    return {"problem": c.name, "budget": c.budget, "gradient_share": c.share, "seeds": c.n_seeds,
            "start_curve": mean(scored["curve"]["start"][0]), "curves": curves, "target_T": T, "target_method": best_bb,
            "target_finals": final_t, "reach_T": reach, "comparisons": comparisons,
            "held_out_vs_start": {m: {"diff_mean": g.get("mean"), "diff_ci95": g.get("ci95"), "n": g.get("n")}
                                  for m, g in gains.items()},
            "held_out_mean": {m: float(np.nanmean(seed_mean(m))) for m in c.methods},
            "held_out_start": mean(start), "env_steps": env, "budgets": {m: c.budget_of(m) for m in c.methods},
            "wall_s": state["wall_s"], "sets": {"curve": c.curve, "target": c.target, "held_out": c.held}}


def contest_markdown(r: dict) -> str:
    ci = lambda x: "—" if x is None else f"[{x[0]:+.3g}, {x[1]:+.3g}]"
    lines = [f"Problem {r['problem']}: B = {r['budget']:,.0f} env-steps per black-box method-seed, the gradient "
             f"methods stopped at {r['gradient_share']:g} B; {r['seeds']} seeds each.  T = {r['target_T']:.4g}, the "
             f"median over seeds of {r['target_method']}'s objective at B on the target set.\n",
             "| method | env-steps per seed (max) | held-out objective (seed mean) | − start, paired (95 % CI) |",
             "|---|---|---|---|", f"| start | 0 | {r['held_out_start']:.4g} | — |"]
    for m, e in r["env_steps"].items():
        g = r["held_out_vs_start"][m]
        lines.append(f"| {m} | {max(e):,} | {r['held_out_mean'][m]:.4g} | {g['diff_mean']:+.3g} {ci(g['diff_ci95'])} |")
    lines += ["", "| gradient − black box (held out) | paired difference (95 % CI) | p (Holm) | per seed | seeds reaching T "
                  "by their budget | hard-limit events: only black box / only gradient (McNemar p) |",
              "|---|---|---|---|---|---|"]
    for cmp in r["comparisons"]:
        ev = "; ".join(f"{e} {x['only_base']}/{x['only_other']} ({x['p']:.2g})" for e, x in cmp["events"].items())
        lines.append(f"| {cmp['gradient']} − {cmp['black_box']} | {cmp['diff_mean']:+.3g} {ci(cmp['diff_ci95'])} | "
                     f"{cmp['p_holm'] if cmp['p_holm'] is None else format(cmp['p_holm'], '.3g')} | "
                     + ", ".join(f"{x:+.3g}" for x in cmp["per_seed"])
                     + f" | {sum(r['reach_T'][cmp['gradient']])}/{r['seeds']} | {ev} |")
    lines += ["", "Wall-clock: " + ", ".join(f"{k} phase {v:.1f} s" for k, v in r["wall_s"].items())
              + " (the methods of a phase run together, so their times are not separable)."]
    return "\n".join(lines) + "\n"


def run(c: Contest, out: str, *, strategy: str | None = None, gate_only: bool = False, force: bool = False,
        log=print, grad_one=None, value_one=None) -> dict:
    """The whole protocol for one problem in ``out`` (resumed where it stopped): the gate, then, if it passes and
    not ``gate_only``, every method × seed, the three sets and the answer.  ``grad_one`` and ``value_one`` (per
    rollout, as engines.grouped_estimator takes them) replace the simulation (tests)."""
    from hicjax.study import plots

    strategy = resolve_strategy(strategy or c.tu.base_cfg.run.strategy)
    values = None
    if value_one is not None:
        values = lambda zs, b: engines.over_candidates(value_one, zs, b, strategy)
    if not claim_dir(out, force=force, digest_=digest(c.resolved()), outputs=OUTPUTS):
        atomic_write(os.path.join(out, "spec.yaml"), yaml.safe_dump({"digest": digest(c.resolved()), **c.resolved()},
                                                                    sort_keys=False))
    gate_path = os.path.join(out, "gate.json")
    if os.path.exists(gate_path):
        gate = json.load(open(gate_path))
    else:
        gate = run_gate(c, strategy, values=values and (lambda zs, b: [r[0] for r in values(zs, b)]), log=log)
        atomic_write(gate_path, json.dumps(gate, indent=1))
        atomic_write(os.path.join(out, "gate.md"), gate_markdown(gate))
    if gate_only or not gate["passed"]:
        if not gate["passed"]:
            log(f"{c.name}: the gate fails, so the contest does not run (no headroom to find at this n)")
        return {"problem": c.name, "gate": gate, "result": None}
    runner = Runner(c, out, strategy, grad_one=grad_one, value_one=value_one, log=log)
    runner.gradient_phase()
    runner.black_box_phase()
    inc = runner.incumbents()
    t0 = time.perf_counter()
    scored = _score_sets(c, inc, strategy, values, log)
    runner.state["wall_s"]["evaluation"] = time.perf_counter() - t0
    result = answer(c, inc, scored, runner.state)
    atomic_write(os.path.join(out, "contest.json"), json.dumps({"gate": gate, **result}, indent=1))
    atomic_write(os.path.join(out, "contest.md"), gate_markdown(gate) + "\n" + contest_markdown(result))
    plots.contest_figure(result, os.path.join(out, "curves.png"))
    log(contest_markdown(result))
    return {"problem": c.name, "gate": gate, "result": result}


def summarize(results: list[dict]) -> tuple[list[dict], str]:
    """Every problem's comparisons (``run``'s results) as one family, Holm-corrected over problems × gradient
    methods: (rows, Markdown).  A problem that failed its gate has no comparison and counts in no family."""
    rows = [dict(cmp) for r in results if r.get("result") for cmp in r["result"]["comparisons"]]
    for r, a in zip(rows, holm([x["p"] if x["p"] is not None else np.nan for x in rows])):
        r["p_holm_problems"] = None if np.isnan(a) else float(a)
    ci = lambda x: "—" if x is None else f"[{x[0]:+.3g}, {x[1]:+.3g}]"
    lines = ["| problem | gate | gradient − black box (held out, 95 % CI) | p, Holm over problems |", "|---|---|---|---|"]
    for r in results:
        g = r["gate"]
        if not r.get("result"):  # gated only, or its gate failed
            verdict = "passes, contest not run" if g["passed"] else "fails"
            lines.append(f"| {r['problem']} | {verdict} ({g['best']['half_widths']:.2f} half-widths) | — | — |")
    for x in rows:
        p = x["p_holm_problems"]
        lines.append(f"| {x['problem']} | passes | {x['gradient']} − {x['black_box']}: {x['diff_mean']:+.3g} "
                     f"{ci(x['diff_ci95'])} | {'—' if p is None else format(p, '.3g')} |")
    return rows, "\n".join(lines) + "\n"
