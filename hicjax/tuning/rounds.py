"""The contest's methods × seeds (hicjax.tuning.contest), advanced in rounds: each round's rollouts of every
method-seed in one batched call, the state checkpointed after every round (state.json)."""

from __future__ import annotations

import json
import os
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hicjax.core.helpers import atomic_write
from hicjax.cycle import plan
from hicjax.tuning import engines, search, tunespec
from hicjax.tuning.tune import optimizer
from hicjax.tuning.tunespec import TuneError

GRADIENT = {"pathwise": "mixed", "alpha": "alpha"}  # gradient method → its estimator (engines.grouped_estimator)
BLACK_BOX = ("random", "cmaes", search.HYBRID)
METHODS = (*GRADIENT, *BLACK_BOX)
CHECKPOINTS = (0.25, 0.5, 0.75, 1.0)  # the curve's budgets, as shares of B


class Runner:
    """Every method-seed of a contest (``c``, a contest.Contest), advanced in rounds, each round's rollouts in one
    batched call; its state (state.json) saved after every round."""

    def __init__(self, c, out: str, strategy: str, *, grad_one=None, value_one=None, log=print):
        self.c, self.out, self.strategy, self.log = c, out, strategy, log
        self.pl = c.tu.plan()
        self.path = os.path.join(out, "state.json")
        self.value_one = value_one or engines.value_fn(c.tu)
        # the gradient methods' estimators, and the pathwise one the hybrid injects (its Tune's estimator is mixed)
        tu_of = lambda m: c.tus[(m, 0)] if (m, 0) in c.tus else c.tus[(search.HYBRID, 0)]
        needed = {*c.gradient, *(["pathwise"] if search.HYBRID in c.black_box else [])}
        self.estimators = {m: engines.grouped_estimator(tu_of(m), strategy, grad_one=grad_one, value_one=self.value_one)
                           for m in needed}
        self.state = json.load(open(self.path)) if os.path.exists(self.path) else {"grad": {}, "bb": {}, "wall_s": {}}

    def save(self) -> None:
        atomic_write(self.path, json.dumps(self.state))

    def batch(self, m: str, k: int, first: int):
        """Method m's training scenarios first.. of seed k (its batch size: the gradient's or the black box's)."""
        tu = self.c.tus[(m, k)] if (m, k) in self.c.tus else self.c.tus[(search.HYBRID, k)]
        return self.pl.batch(tu.batch, tu.seed, first=first)

    # -------------------------------------------------------------------------------------- gradient

    def gradient_phase(self) -> None:
        c = self.c
        if not c.gradient:
            return
        n_steps = max(c.grad_steps.values())
        opts = {m: optimizer(c.tus[(m, 0)], c.grad_steps[m]) for m in c.gradient}
        st = self.state["grad"]
        for m in c.gradient:
            for k in range(c.n_seeds):
                key = f"{m}/{k}"
                if key not in st:
                    z = c.tus[(m, k)].z0()
                    st[key] = {"z": {n: float(v) for n, v in z.items()}, "opt": self._leaves(opts[m].init(z)),
                               "step": 0, "env_steps": 0, "records": [{"step": 0, "env_steps": 0,
                                                                       "z": {n: float(v) for n, v in z.items()}}]}
        t0, wall0 = time.perf_counter(), self.state["wall_s"].get("gradient", 0.0)
        for step in range(min(st[f"{m}/0"]["step"] for m in c.gradient), n_steps):
            for m in c.gradient:
                if step >= c.grad_steps[m] or st[f"{m}/0"]["step"] > step:
                    continue
                seeds = [st[f"{m}/{k}"] for k in range(c.n_seeds)]
                zs = [{n: plan.as_float(v) for n, v in s["z"].items()} for s in seeds]
                res = self.estimators[m](zs, [self.batch(m, k, step * c.tus[(m, k)].batch) for k in range(c.n_seeds)],
                                         step)
                for k, (s, (v, _, g, n_bad, simulated, info)) in enumerate(zip(seeds, res)):
                    s["env_steps"] += simulated * c.steps_per_rollout
                    if g is not None and all(np.isfinite(float(x)) for x in g.values()):
                        z = {n: plan.as_float(x) for n, x in s["z"].items()}
                        opt_state = self._restore(opts[m].init(z), s["opt"])
                        updates, opt_state = opts[m].update(g, opt_state, z)
                        s["z"] = {n: float(x) for n, x in optax.apply_updates(z, updates).items()}
                        s["opt"] = self._leaves(opt_state)
                    s["step"] = step + 1
                    s["records"].append({"step": step + 1, "env_steps": s["env_steps"], "train_objective": v,
                                         "bad_rollouts": n_bad, "z": dict(s["z"]), **info})
                self.log(f"  {m} step {step + 1}/{c.grad_steps[m]}: training objective "
                         + ", ".join(f"{s['records'][-1]['train_objective']:.4g}" for s in seeds) + " (seeds)")
            self.state["wall_s"]["gradient"] = wall0 + time.perf_counter() - t0
            self.save()

    @staticmethod
    def _leaves(opt_state) -> list:
        return [np.asarray(x).tolist() for x in jax.tree_util.tree_leaves(opt_state)]

    @staticmethod
    def _restore(template, leaves: list):
        flat, treedef = jax.tree_util.tree_flatten(template)
        return jax.tree_util.tree_unflatten(treedef, [jnp.asarray(x, dtype=l.dtype) for x, l in zip(leaves, flat)])

    # ------------------------------------------------------------------------------------- black box

    def black_box_phase(self) -> None:
        c, st = self.c, self.state["bb"]
        grads = {k: [] for k in range(c.n_seeds)}  # the hybrid's gradient per generation, ∂F/∂u
        for k in range(c.n_seeds):
            grads[k] = st.get(f"{search.HYBRID}/{k}", {}).get("grads", [])
        props = self._proposals(grads)
        t0, wall0 = time.perf_counter(), self.state["wall_s"].get("black_box", 0.0)
        rnd = 0
        while True:
            todo = [(m, k) for m in c.black_box for k in range(c.n_seeds)
                    if len(st[f"{m}/{k}"]["scores"]) < c.candidates[m]]
            if not todo:
                break
            need = [k for m, k in todo if m == search.HYBRID
                    and len(st[f"{m}/{k}"]["scores"]) // c.lam >= len(grads[k])]
            if need:  # the hybrid's gradients at each seed's mean, all seeds in one call
                us = [np.clip(props[f"{search.HYBRID}/{k}"].incumbent(), search._U_EPS, 1 - search._U_EPS)
                      for k in need]
                gens = [len(grads[k]) for k in need]
                res = self.estimators["pathwise"]([search._z_of_u(c.tu, u) for u in us],
                                                  [self.batch(search.HYBRID, k, gen * c.bb_batch)
                                                   for k, gen in zip(need, gens)],
                                                  gens[0])
                for k, u, (_, _, g, _, simulated, _) in zip(need, us, res):
                    g_u = np.zeros(len(u)) if g is None else np.array([float(g[p.key]) for p in c.tu.params]) \
                        / (u * (1 - u))
                    grads[k].append({"g": g_u.tolist(), "rollouts": int(simulated)})
                    st[f"{search.HYBRID}/{k}"]["grads"] = grads[k]
            blocks = []  # (key, candidate indices, their u, the batch they are scored on)
            for m, k in todo:
                key, done = f"{m}/{k}", len(st[f"{m}/{k}"]["scores"])
                js = list(range(done, min(done + c.lam, c.candidates[m])))
                first = 0 if m == "random" else (done // c.lam) * c.bb_batch  # random: every draw on batch 0
                blocks.append((key, js, [props[key].candidate(j) for j in js], self.batch(m, k, first)))
            zs, bs = [], []
            for _, js, us, b in blocks:
                zs += [search._z_of_u(c.tu, u) for u in us]
                bs += [b] * len(js)
            vals = [r[0] for r in engines.over_pairs(self.value_one, zs, bs, self.strategy, tunespec.GROUP_ROLLOUTS)]
            i = 0
            for key, js, us, _ in blocks:
                s, m = st[key], key.split("/")[0]
                for u in us:
                    v = np.asarray(vals[i], float)
                    score = float(np.mean(v)) if np.all(np.isfinite(v)) else float("inf")
                    props[key].tell(u, score)
                    s["scores"].append({"u": [float(x) for x in u], "score": score})
                    i += 1
                done = len(s["scores"])
                env = self._bb_env_steps(m, done, s.get("grads", []))
                if env > c.budget_of(m):
                    raise AssertionError(f"{key} spent {env:,} env-steps of a budget of {c.budget_of(m):,.0f}")
                s["records"].append({"candidates": done, "env_steps": env,
                                     "u": [float(x) for x in props[key].incumbent()]})
            rnd += 1
            self.state["wall_s"]["black_box"] = wall0 + time.perf_counter() - t0
            self.save()
            self.log(f"  black-box round {rnd}: " + ", ".join(
                f"{m} {len(st[f'{m}/0']['scores'])}/{c.candidates[m]}" for m in c.black_box))

    def _proposals(self, grads: dict) -> dict:
        """Every black-box method-seed's proposal stream ({"m/k": search._Proposals}), its saved scores replayed
        (the same draws and generations); the hybrid's looks up its injected gradients in ``grads`` (seed -> list)."""
        c, st, props = self.c, self.state["bb"], {}
        for m in c.black_box:
            for k in range(c.n_seeds):
                key = f"{m}/{k}"
                lookup = (lambda u, gen, k=k: np.asarray(grads[k][gen]["g"])) if m == search.HYBRID else None
                props[key] = p = search._Proposals(c.tus[(m, k)], m, c.candidates[m], lookup)
                s = st.setdefault(key, {"scores": [], "records": [], "grads": []})
                for i, saved in enumerate(s["scores"]):
                    u = p.candidate(i)
                    if not np.allclose(saved["u"], u, rtol=0.0, atol=1e-9):
                        raise TuneError(f"{self.path}: saved score {i} of {key} is of another candidate than this spec "
                                        "draws (written by another spec or hicjax version); rerun with --force")
                    p.tell(u, saved["score"])
        return props

    def _bb_env_steps(self, m: str, done: int, grads: list) -> int:
        return (done * self.c.bb_batch + sum(g["rollouts"] for g in grads)) * self.c.steps_per_rollout

    # ----------------------------------------------------------------------------------- incumbents

    def incumbents(self) -> dict:
        """{method: [[(env_steps, z) at each curve checkpoint within its budget] per seed]}: the last record whose
        env-steps are within share × B (the start point where none is)."""
        c, out = self.c, {}
        z0 = {k: float(v) for k, v in c.tu.z0().items()}
        for m in c.methods:
            out[m] = []
            for k in range(c.n_seeds):
                if m in GRADIENT:
                    recs = [(r["env_steps"], r["z"]) for r in self.state["grad"][f"{m}/{k}"]["records"]]
                else:
                    recs = [(r["env_steps"], {n: float(v) for n, v in search._z_of_u(c.tu, r["u"]).items()})
                            for r in self.state["bb"][f"{m}/{k}"]["records"]]
                row = []
                for frac in CHECKPOINTS:
                    if frac * c.budget > c.budget_of(m) * (1 + 1e-9):
                        break
                    within = [r for r in recs if r[0] <= frac * c.budget]
                    row.append(within[-1] if within else (0, z0))
                out[m].append(row)
        return out
