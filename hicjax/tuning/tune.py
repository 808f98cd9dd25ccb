"""`hicjax tune`: tuning traced parameters (gains, thresholds, the shape of b(s)) on a spec of
``hicjax.tuning.objective``, by gradients with optax and, at the same budget of simulated env-steps, by the baselines
of ``hicjax.tuning.search``; then all candidates on the same held-out scenarios, paired against the base config.

The protocol, shared by every method: training batches of ``batch`` scenarios (seed), a fixed validation
batch (validation.seed) on which the incumbent is scored at checkpoints spread evenly over the training budget,
and the candidate each method ships is its best validated one among the feasible ones, the base config included
(``selection.best_of``): those that cross no hard limit (``objective.EVENTS``, each apart) in more validation
rollouts than the base config.  Every method gets the same training env-steps (the searches within one of their
generations: ``search.plan_candidates``); validation costs the same for every method and is reported beside the
training env-steps.  Everything is checkpointed: rerunning resumes.
"""

from __future__ import annotations

import json
import os
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax
import yaml
from scipy import stats as st

from hicjax.core import config as config_mod
from hicjax.core.helpers import atomic_write, claim_dir, write_csv
from hicjax.cycle import plan
from hicjax.cycle.batch import resolve_strategy
from hicjax.study.statistics import holm, mean_interval, paired, paired_events
from hicjax.tuning.engines import batch_estimator, batch_values_many
from hicjax.tuning.objective import EVENTS, TERMS
from hicjax.tuning.selection import Validator, best_of, events_text, shipped
from hicjax.tuning.tunespec import Tune

MAX_BAD_STEPS = 3  # consecutive steps without a finite gradient before the run is declared diverged


def optimizer(tu: Tune, steps: int | None = None):
    """Adam at tu.lr, cosine-decayed to a tenth over ``steps`` (default tu.steps), after global-norm clipping."""
    return optax.chain(optax.clip_by_global_norm(tu.clip),
                       optax.adam(optax.cosine_decay_schedule(tu.lr, steps or tu.steps, alpha=0.1)))


class _State:
    """The loop's state (z, optimizer state, history, validations, best, env-steps), checkpointed as JSON."""

    def __init__(self, tu: Tune, opt, path: str):
        self.tu, self.path = tu, path
        self.z = tu.z0()
        self.opt_state = opt.init(self.z)
        self.history, self.validations, self.step, self.best, self.env_steps = [], [], 0, None, 0
        self.wall_before, self.t0 = 0.0, time.perf_counter()  # [s] wall time of earlier runs, this run's start

    @property
    def wall_s(self) -> float:
        """Wall time of the loop so far [s], summed over the runs that resumed it."""
        return self.wall_before + time.perf_counter() - self.t0

    def resume(self, log) -> None:
        with open(self.path) as fh:
            ck = json.load(fh)
        self.z = {k: plan.as_float(v) for k, v in ck["z"].items()}
        leaves, treedef = jax.tree_util.tree_flatten(self.opt_state)
        self.opt_state = jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype=l.dtype) for x, l in
                                                                zip(ck["opt_state"], leaves)])
        for k in ("history", "validations", "step", "best", "env_steps"):
            setattr(self, k, ck[k])
        self.wall_before = ck.get("wall_s", 0.0)
        log(f"resuming {os.path.dirname(self.path)} at step {self.step} of {self.tu.steps}")

    def save(self, step: int) -> None:
        atomic_write(self.path, json.dumps({
            "digest": self.tu.digest(), "step": step, "z": {k: float(v) for k, v in self.z.items()},
            "opt_state": [np.asarray(x).tolist() for x in jax.tree_util.tree_leaves(self.opt_state)],
            "history": self.history, "validations": self.validations, "best": self.best,
            "env_steps": self.env_steps, "wall_s": self.wall_s}, indent=1))


def _validate(st: _State, validator: Validator, step: int, log) -> None:
    z = {k: float(v) for k, v in st.z.items()}
    r = {"step": step, "env_steps": st.env_steps, **validator(st.z), "z": z,
         "values": {k: float(x) for k, x in st.tu.values(st.z).items()}, **({} if st.validations else {"base": True})}
    st.validations.append(r)
    base = st.validations[0]
    st.best = best_of(st.validations[1:], base)
    log(f"  validation after step {step}: objective {r['objective']:.5g}, rollouts with a hard-limit event "
        f"{events_text(r)} (base {events_text(base)}){'  ← best' if st.best is r and step else ''}")


def run(tu: Tune, out: str, *, log=print, strategy: str | None = None, gradient=None, values=None,
        force: bool = False) -> dict:
    """The gradient loop; resumes from ``out``/checkpoint.json when ``out`` holds this spec's run (a non-empty
    directory of anything else is refused unless ``force``).  Returns the result dict (also result.json):
    status ("done" or "diverged"), the best validated parameters, the history and the validations.
    ``gradient`` replaces the batch estimator (z, batch, step) -> (value, terms, grad, n_bad, rollouts) and
    ``values`` the validation's per-rollout evaluation (tests)."""
    strategy = resolve_strategy(strategy or tu.base_cfg.run.strategy)
    resumed = claim_dir(out, force=force, digest_=tu.digest(), outputs=OUTPUTS)
    opt = optimizer(tu)
    st = _State(tu, opt, os.path.join(out, "checkpoint.json"))
    if resumed and os.path.exists(st.path):
        st.resume(log)
    elif not resumed:
        atomic_write(os.path.join(out, "spec.yaml"), yaml.safe_dump({"digest": tu.digest(), **tu.resolved},
                                                                    sort_keys=False))
    pl = tu.plan()
    steps_per_rollout = pl.spec.steps
    gradient = gradient or batch_estimator(tu, strategy)
    validator = Validator(tu, strategy, values)
    if not st.validations:
        _validate(st, validator, 0, log)
        st.save(0)
    status, bad_run = "done", 0
    for step in range(st.step, tu.steps):
        t0 = time.perf_counter()
        v, terms, g, n_bad, simulated, *extra = gradient(st.z, pl.batch(tu.batch, tu.seed, first=step * tu.batch),
                                                         step)
        st.env_steps += simulated * steps_per_rollout
        vals = {k: float(x) for k, x in tu.values(st.z).items()}
        rec = {"step": step, "objective": v, **{f"term_{k}": x for k, x in terms.items()}, "bad_rollouts": n_bad,
               "grad_norm": float(optax.tree.norm(g)) if g is not None else float("nan"),
               "env_steps": st.env_steps, "s": time.perf_counter() - t0, **vals, **(extra[0] if extra else {})}
        st.history.append(rec)
        if g is None or not np.isfinite(rec["grad_norm"]):
            bad_run += 1
            log(f"step {step}: no finite gradient ({n_bad} of {tu.batch} rollouts non-finite); step skipped")
            if bad_run >= MAX_BAD_STEPS:
                status = "diverged"
                log(f"stopping: {bad_run} consecutive steps without a finite gradient (diverged); the best validated "
                    f"parameters are kept")
                st.save(step + 1)
                break
            continue
        bad_run = 0
        updates, st.opt_state = opt.update(g, st.opt_state, st.z)
        st.z = optax.apply_updates(st.z, updates)
        log(f"step {step + 1:3d}/{tu.steps}  objective {v:.5g}  |g| {rec['grad_norm']:.3g}  "
            + "  ".join(f"{k}={x:.4g}" for k, x in vals.items())
            + f"  ({rec['s']:.1f} s{', ' + str(n_bad) + ' bad rollouts skipped' if n_bad else ''})")
        if (step + 1) % tu.val_every == 0 or step + 1 == tu.steps:
            _validate(st, validator, step + 1, log)
        if (step + 1) % tu.checkpoint_every == 0 or step + 1 == tu.steps or (step + 1) % tu.val_every == 0:
            st.save(step + 1)
    return _write_result(tu, out, st, status, st.wall_s)


def _write_result(tu: Tune, out: str, st: _State, status: str, wall: float) -> dict:
    final = {k: float(x) for k, x in tu.values(st.z).items()}
    if st.history:
        write_csv(os.path.join(out, "history.csv"), st.history, list(st.history[0]))
    result = {"status": status, "steps_done": len(st.history), "wall_time_s": wall, "final": final,
              "final_z": {k: float(v) for k, v in st.z.items()}, "best": st.best, "engine": tu.engine,
              "estimator": tu.estimator, "env_steps": st.env_steps, "history": st.history,
              "validations": st.validations}
    if st.best is not None and shipped(st.best):
        write_config(tu, st.best["z"], os.path.join(out, "best.yaml"),
                     f"tuned by hicjax tune ({out}): validation objective {st.best['objective']:.5g} at step "
                     f"{st.best['step']}")
    atomic_write(os.path.join(out, "result.json"), json.dumps(result, indent=1))
    return result


def write_config(tu: Tune, z: dict, path: str, note: str) -> None:
    """The base config with the tuned values as a config file hicjax run accepts."""
    cfg = tu.config_at({k: plan.as_float(v) for k, v in z.items()})
    atomic_write(path, f"# {note}\n# changed: {json.dumps(tu.overrides_at(z))}\n"
                 + yaml.safe_dump(config_mod.to_dict(cfg), sort_keys=False))


OUTPUTS = ("checkpoint.json", "history.csv", "best.yaml", "result.json", "evaluation.md", "evaluation.json",
           "evaluation.png", "search-random.json", "search-grid.json", "search-cmaes.json", "search-cmaes_grad.json")


# ---------------------------------------------------------------------------------- held-out evaluation

def evaluate(tu: Tune, candidates: dict, *, strategy: str | None = None, values: Callable | None = None,
             log=print) -> list[dict]:
    """Every candidate {name: z} on the same eval.rollouts held-out scenarios (eval.seed); the first is the
    reference (the base config).  One row per candidate: the objective's mean and interval, the paired
    difference to the reference (paired t, 95 %), the rollouts with each hard-limit event and McNemar's exact p
    of those events paired with the reference's (``{event}_p``), the terms' means, and ``values``: the
    objective per held-out scenario (eval.rollouts,), so that any two candidates can be paired later."""
    strategy = resolve_strategy(strategy or tu.base_cfg.run.strategy)
    held = tu.plan().batch(tu.eval_rollouts, tu.eval_seed)
    zs = {name: {k: plan.as_float(x) for k, x in z.items()} for name, z in candidates.items()}
    t0 = time.perf_counter()
    if values is None:  # every candidate in as few compiled calls as fit (engines.over_candidates)
        results = dict(zip(zs, batch_values_many(tu, list(zs.values()), held, strategy)))
    else:
        results = {name: values(z, held) for name, z in zs.items()}
    log(f"held-out evaluation: {len(zs)} candidates × {tu.eval_rollouts} rollouts in {time.perf_counter() - t0:.1f} s")
    rows, ref, ref_aux = [], None, None
    for name, z in zs.items():
        v, aux = results[name]
        v = np.asarray(v, float)
        ref, ref_aux = (v, aux) if ref is None else (ref, ref_aux)
        s, d = mean_interval(v), paired(ref, v)
        ev = {k: paired_events(ref_aux[k], aux[k]) for k in EVENTS}
        rows.append({"candidate": name, "objective_mean": s.get("mean"), "objective_ci95": s.get("ci95"),
                     "diff_mean": d.get("mean", 0.0), "diff_ci95": d.get("ci95", [0.0, 0.0]), "d_z": d.get("d_z"),
                     "p": d.get("p"), "excludes_zero": d.get("excludes_zero", False), "n": int(np.sum(np.isfinite(v))),
                     "nonfinite": int(np.sum(~np.isfinite(v))),
                     **{k: int(np.sum(np.asarray(aux[k]) > 0)) for k in EVENTS},
                     # McNemar's exact p of the paired events against the reference (discordant scenarios)
                     **{f"{k}_p": ev[k]["p"] for k in EVENTS},
                     **{f"term_{k}": float(np.nanmean(aux[k])) for k in TERMS if k in aux},
                     **{k: float(x) for k, x in tu.values(z).items()}, "values": v.tolist()})
        log(f"held-out {name}: objective {rows[-1]['objective_mean']:.5g}, paired difference "
            f"{rows[-1]['diff_mean']:+.4g} [{rows[-1]['diff_ci95'][0]:+.4g}, {rows[-1]['diff_ci95'][1]:+.4g}]")
    return rows


def correct_for_methods(rows: list[dict], alpha: float = 0.05) -> list[dict]:
    """The m = len(rows) − 1 comparisons of every method's row with the reference (rows[0]) as one family: each
    row after the first gets ``p_holm`` (Holm's adjusted p of its paired t), ``diff_ci_corrected`` (the paired
    interval at 1 − alpha/m, Bonferroni's, which excludes zero only where Holm also rejects) and
    ``excludes_zero_corrected``; the uncorrected fields stay beside them.  A method that shipped nothing counts
    in m (it was compared: its row is the reference's)."""
    m = len(rows) - 1
    adj = holm([r.get("p") if r.get("p") is not None else np.nan for r in rows[1:]])
    out = [{**rows[0], "p_holm": None, "diff_ci_corrected": [0.0, 0.0], "excludes_zero_corrected": False}]
    for r, ph in zip(rows[1:], adj):
        if "values" in rows[0] and "values" in r:
            d = paired(np.asarray(rows[0]["values"], float), np.asarray(r["values"], float), alpha=alpha / max(m, 1))
            ci = d.get("ci95", [0.0, 0.0])
        else:  # a table without its per-scenario values: the same paired t interval, widened to 1 − alpha/m
            n, (lo, hi), mean = r["n"], r["diff_ci95"], r["diff_mean"]
            w = st.t.ppf(1.0 - alpha / (2.0 * max(m, 1)), n - 1) / st.t.ppf(0.975, n - 1) if n > 1 else np.nan
            ci = [mean - w * (mean - lo), mean + w * (hi - mean)]
        out.append({**r, "p_holm": None if np.isnan(ph) else float(ph), "diff_ci_corrected": [float(x) for x in ci],
                    "excludes_zero_corrected": bool(ci[0] > 0.0 or ci[1] < 0.0)})
    return out


def versus(rows: list[dict], reference: str) -> list[dict]:
    """Every other candidate of ``rows`` (tune.evaluate's, with their per-scenario ``values``) paired with the
    candidate named ``reference`` on the same held-out scenarios: [{candidate, diff_mean, diff_ci95,
    excludes_zero, n}] (candidate − reference, paired t, 95 %)."""
    ref = np.asarray(next(r for r in rows if r["candidate"] == reference)["values"], float)
    out = []
    for r in rows:
        if r["candidate"] != reference:
            d = paired(ref, np.asarray(r["values"], float))
            out.append({"candidate": r["candidate"], "diff_mean": d.get("mean", 0.0),
                        "diff_ci95": d.get("ci95", [0.0, 0.0]), "excludes_zero": d.get("excludes_zero", False),
                        "n": d.get("n", 0)})
    return out


def half_gain_env_steps(curves: dict, base: float) -> dict:
    """{method: training env-steps at which its validated incumbent first gained half of the best gain over
    the base config that any method reached (None if it never did)}; ``curves`` {method: [(env_steps, obj)]}."""
    best = min(min(o for _, o in c) for c in curves.values())
    target = base - 0.5 * (base - best)
    out = {}
    for m, c in curves.items():
        hit = [e for e, o in c if o <= target]
        out[m] = int(min(hit)) if hit and best < base else None
    return out


def _versus_gradient(rows: list[dict]) -> tuple[list[dict], list[str]]:
    """Every other candidate against the gradient's (rows[1]), paired on the same scenarios: (``versus``'s
    rows, their Markdown table lines)."""
    grad = rows[1]["candidate"]
    vs = versus(rows, grad)
    diff = lambda r: f"{r['diff_mean']:+.4g} [{r['diff_ci95'][0]:+.4g}, {r['diff_ci95'][1]:+.4g}]"
    return vs, ["", f"| candidate | − {grad}, paired (95 % CI) |", "|---|---|"] + [
        f"| {r['candidate']} | " + (f"**{diff(r)}**" if r["excludes_zero"] else diff(r)) + " |" for r in vs]


def tune_and_compare(tu: Tune, out: str, *, search: bool = True, evaluate_: bool = True, force: bool = False,
                     strategy: str | None = None, log=print) -> dict:
    """The whole protocol: the gradient run, the baselines at its training budget, and the held-out paired
    evaluation of every method's candidate (evaluation.json / .md / .png).  Returns {"result", "searches",
    "rows", "half_gain"}."""
    from hicjax.study import plots, tables
    from hicjax.tuning import search as search_mod

    strategy = resolve_strategy(strategy or tu.base_cfg.run.strategy)
    res = run(tu, out, log=log, strategy=strategy, force=force)
    walls = {"gradient": res["wall_time_s"]}  # [s] each method's, summed over the runs that resumed it
    searches = {}
    if search:
        rollouts = res["env_steps"] // tu.rollout_steps()
        for m in (*search_mod.METHODS, *([search_mod.HYBRID] if tu.hybrid else [])):
            searches[m] = search_mod.run(tu, m, out, budget_rollouts=rollouts,
                                         checkpoints=max(1, len(res["validations"]) - 1),
                                         base_validation=res["validations"][0], strategy=strategy, log=log)
            walls[m] = searches[m]["wall_s"]
    base_val = res["validations"][0]
    curves = {"gradient": [(r["env_steps"], r["objective"]) for r in res["validations"]]}
    curves.update({m: [(0, base_val["objective"])] + [(r["env_steps"], r["objective"]) for r in s["validations"]]
                   for m, s in searches.items()})
    half = half_gain_env_steps(curves, base_val["objective"])
    out_d = {"result": res, "searches": searches, "half_gain": half, "wall_s": walls, "rows": None}
    if not evaluate_:
        return out_d
    bests = {f"gradient ({tu.estimator})": ("gradient", res["best"]),
             **{f"{m} search": (m, s["best"]) for m, s in searches.items()}}
    cands = {"base config": {k: float(v) for k, v in tu.z0().items()},
             **{name: b["z"] for name, (_, b) in bests.items() if shipped(b)}}
    by_name = {r["candidate"]: r for r in evaluate(tu, cands, strategy=strategy, log=log)}
    train = {"gradient": res["env_steps"], **{m: s["env_steps"] for m, s in searches.items()}}
    rows = [{**by_name["base config"], "shipped": False, "train_env_steps": 0}]
    rows = correct_for_methods(rows + [  # a method that ships nothing stands at the base config's numbers
        {**(by_name.get(name) or {**by_name["base config"], "candidate": f"{name} (= base config)"}),
         "shipped": shipped(b), "train_env_steps": train[m]} for name, (m, b) in bests.items()])
    units = {**tu.column_units(), "train_env_steps": "env-steps"}
    table = tables.evaluation_table(rows, units)
    budget = res["env_steps"]
    lines = [f"Held-out evaluation: {tu.eval_rollouts} scenarios (seed {tu.eval_seed}), every candidate on the same "
             f"ones; paired difference to the base config with its paired-t 95 % interval.  Training budget "
             f"{budget:,} simulated env-steps, the gradient's ({tu.steps} steps × {tu.batch} scenarios), and every "
             f"other method's within one of its generations (train_env_steps); each method ships its best candidate "
             f"on validation ({tu.val_rollouts} scenarios, seed {tu.val_seed}, {len(res['validations']) - 1} "
             f"checkpoints), the base config included: shipped = false where none beat it.  This table reports, never "
             f"picks; corrected for the {len(rows) - 1} methods: Bonferroni's interval, Holm's p.\n", table, "",
             "| method | wall [s] | env-steps to half the best gain |", "|---|---|---|"]
    lines += [f"| {m} | {walls.get(m, float('nan')):.1f} | {half[m] if half[m] is not None else 'never'} |" for m in curves]
    vs_grad, vs_lines = _versus_gradient(rows)
    lines += vs_lines
    atomic_write(os.path.join(out, "evaluation.md"), "\n".join(lines) + "\n")
    atomic_write(os.path.join(out, "evaluation.json"), json.dumps(
        {"rows": rows, "units": units, "curves": curves, "half_gain": half, "wall_s": walls,
         "eval_rollouts": tu.eval_rollouts, "budget_env_steps": budget, "train_env_steps": train,
         "versus_gradient": vs_grad}, indent=1))
    plots.tuning_figure(curves, rows, os.path.join(out, "evaluation.png"))
    out_d["rows"] = rows
    log("\n".join(lines))
    return out_d
