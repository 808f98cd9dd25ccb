"""`hicjax gradcheck SPEC --diagnose`: where the pathwise gradient's bias comes from.

For each interaction type on its own constructed scenario set (``INTERACTIONS``: the spec's base config with
only that event, at probability 1; ``scan`` with none), at the spec's initial z and on common random numbers:
- per objective term and parameter, the pathwise derivative (forward mode: the jvp of every term along each
  parameter) against central finite differences at two steps, h and h/4 (does the FD itself agree with
  itself? where the term is smooth the two agree; across a jump the smaller step sees fewer rollouts switch);
- per interaction, the cosine over the parameters between the pathwise and the FD gradient of the objective
  (the weighted sum of the terms);
- the tangent norm ‖∂p_t/∂θ‖ of the TCP position over the horizon, per parameter, on the set's first
  rollout: a tangent that grows by orders of magnitude marks the contacts and switches that make the
  pathwise derivative of a long rollout uninformative.
Written to OUT: diagnosis.csv (interaction × term × parameter), diagnosis.md (the tables), diagnosis.png.
"""

from __future__ import annotations

import copy
import os
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core import config as config_mod
from hicjax.core.helpers import atomic_write, write_csv
from hicjax.cycle import plan
from hicjax.tuning.engines import loss_fn, over_batch, over_candidates, rollout_at, value_fn
from hicjax.tuning.gradcheck import cosine
from hicjax.tuning.objective import TERMS
from hicjax.tuning.tunespec import Tune

# interaction type → the events it switches on (the others off)
INTERACTIONS = {"scan": (), "push": ("push",), "turn": ("turn",), "sneeze": ("sneeze",), "grasp": ("grasp",),
                "approach": ("approach",), "contact": ("contact",)}
_FNS: dict = {}


def term_jvp(tu: Tune) -> Callable:
    """((z, dz), scenario, variation, key) -> (objective, terms, d objective, d terms) along dz, one rollout."""
    key = ("terms", tu.loss_digest(), jax.config.jax_enable_x64)
    if key not in _FNS:
        loss = loss_fn(tu, tu.plan())

        def f(zdz, sc, var, k):
            (v, aux), (dv, daux) = jax.jvp(lambda z_: loss(z_, sc, var, k), (zdz[0],), (zdz[1],))
            return v, aux, dv, daux
        _FNS[key] = jax.jit(f)
    return _FNS[key]


def tangent_norms(tu: Tune) -> Callable:
    """((z, dz), scenario, variation, key) -> (T,) ‖∂p_t/∂θ · dz‖ of the TCP position per window
    [m per unit z]."""
    key = ("tangent", tu.loss_digest(), jax.config.jax_enable_x64)
    if key not in _FNS:
        traj = rollout_at(tu, tu.plan())
        f = lambda zdz, sc, var, k: jnp.linalg.norm(jax.jvp(lambda z_: traj(z_, sc, var, k).p, (zdz[0],),
                                                            (zdz[1],))[1], axis=-1)
        _FNS[key] = jax.jit(f)
    return _FNS[key]


def interaction_batch(tu: Tune, events: tuple, n: int, seed: int):
    """n scenarios of the spec's base config with only ``events`` switched on (probability 1)."""
    over = {f"scenario.{e}.prob": float(e in events) for e in config_mod.EVENTS}
    return plan.make_plan(config_mod.apply_overrides(copy.deepcopy(tu.base_cfg), over)).batch(n, seed)


def measure(tu: Tune, n: int, h: float, strategy: str, interactions: dict = INTERACTIONS, log=print,
            fns: tuple | None = None, keys: list[str] | None = None) -> tuple[list[dict], dict]:
    """(rows {interaction, term, key, pathwise, fd_h, fd_h4}, {interaction: tangent norms (P, T)}) for the
    parameters ``keys`` (default: all of the spec's; the others stay at z0).  ``fns`` = (term_jvp, value,
    tangent) replaces the simulation (tests)."""
    jvp_f, value_f, tangent_f = fns or (term_jvp(tu), value_fn(tu), tangent_norms(tu))
    z0, keys = tu.z0(), keys or [p.key for p in tu.params]
    unit = lambda k: {q: jnp.asarray(q == k, jnp.result_type(z0[q])) for q in z0}
    rows, tangents = [], {}
    for name, events in interactions.items():
        b = interaction_batch(tu, events, n, tu.seed + 300)
        path = {k: over_batch(jvp_f, (z0, unit(k)), b, strategy) for k in keys}  # (v, aux, dv, daux)
        fd = {}
        for step in (h, h / 4):
            shifted = [{**z0, k: plan.as_float(z0[k] + s * step)} for k in keys for s in (1.0, -1.0)]
            vals = over_candidates(value_f, shifted, b, strategy, tu.group_for(len(shifted), int(b.keys.shape[0])))
            fd[step] = {k: (vals[2 * i], vals[2 * i + 1]) for i, k in enumerate(keys)}
        for k in keys:
            for term in ("objective", *TERMS):
                pw = path[k][2] if term == "objective" else path[k][3][term]
                diff = lambda st: (fd[st][k][0][0] - fd[st][k][1][0]) if term == "objective" else \
                    (fd[st][k][0][1][term] - fd[st][k][1][1][term])
                ok = np.isfinite(pw) & np.isfinite(diff(h)) & np.isfinite(diff(h / 4))
                rows.append({"interaction": name, "term": term, "key": k, "pathwise": float(np.mean(pw[ok])),
                             "fd_h": float(np.mean(diff(h)[ok]) / (2 * h)),
                             "fd_h4": float(np.mean(diff(h / 4)[ok]) / (h / 2)), "rollouts": int(ok.sum())})
        one = jax.tree_util.tree_map(lambda x: x[:1], b)
        tangents[name] = np.stack([np.asarray(over_batch(tangent_f, (z0, unit(k)), one, strategy))[0] for k in keys])
        log(f"diagnosis: {name} done ({n} scenarios)")
    return rows, tangents


def summary(rows: list[dict], tangents: dict, weights: dict) -> list[dict]:
    """Per interaction and term (objective and each weighted term): cos(pathwise, FD h) over the parameters,
    cos(FD h, FD h/4) (the FD's own consistency), and the tangent's growth (largest over the first window's)."""
    out = []
    for name in dict.fromkeys(r["interaction"] for r in rows):
        for term in ("objective", *[t for t in TERMS if weights.get(t)]):
            sel = [r for r in rows if r["interaction"] == name and r["term"] == term]
            pw, f1, f4 = (np.array([r[c] for r in sel]) for c in ("pathwise", "fd_h", "fd_h4"))
            tn = tangents[name]
            growth = float(np.max(tn) / max(float(np.max(tn[:, : max(1, tn.shape[1] // 20)])), 1e-12))
            out.append({"interaction": name, "term": term, "cos_pathwise_fd": cosine(pw, f1), "cos_fd_fd": cosine(f1, f4),
                        "tangent_growth": growth if term == "objective" else float("nan")})
    return out


def run(tu: Tune, out: str, n: int, h: float, strategy: str, log=print, keys: list[str] | None = None,
        interactions: list[str] | None = None) -> list[dict]:
    """``measure`` on ``interactions`` (names of INTERACTIONS; default all) into ``out``: diagnosis.csv,
    diagnosis.md (the cosines per interaction and term), diagnosis.png."""
    from hicjax.study import plots

    unknown = sorted(set(interactions or ()) - set(INTERACTIONS))
    if unknown:
        raise config_mod.ConfigError(f"--interactions: {unknown} are not interaction types ({list(INTERACTIONS)})")
    keys = keys or [p.key for p in tu.params]
    os.makedirs(out, exist_ok=True)
    chosen = {k: INTERACTIONS[k] for k in (interactions or INTERACTIONS)}
    rows, tangents = measure(tu, n, h, strategy, chosen, log=log, keys=keys)
    write_csv(os.path.join(out, "diagnosis.csv"), rows, list(rows[0]))
    table = summary(rows, tangents, tu.weights)
    lines = [f"Pathwise against central FD (h = {h:g} and h/4 in z) per interaction type ({n} scenarios each, "
             f"the spec's initial z), cosines over the {len(keys)} parameters:", "",
             "| interaction | term | cos(pathwise, FD h) | cos(FD h, FD h/4) | tangent growth |",
             "|---|---|---|---|---|"]
    lines += [f"| {r['interaction']} | {r['term']} | {r['cos_pathwise_fd']:.3f} | {r['cos_fd_fd']:.3f} | "
              f"{r['tangent_growth']:.3g} |" for r in table]
    atomic_write(os.path.join(out, "diagnosis.md"), "\n".join(lines) + "\n")
    plots.diagnosis_figure(table, tangents, keys, os.path.join(out, "diagnosis.png"))
    log("\n".join(lines))
    return table
