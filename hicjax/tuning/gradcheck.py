"""`hicjax gradcheck SPEC`: how informative the pathwise gradient of a tuning spec's batch-mean objective is,
and the spec's own estimator (``engines.batch_estimator``: mixed, alpha or zeroth), per parameter and batch size.

For each batch size n and each of R independent scenario batches (seeds seed+100+r): the pathwise derivative
of the batch-mean objective (the spec's engine), the spec's estimate where its estimator is not the pathwise one,
and a central finite difference (F(z + h e_i) − F(z − h e_i)) / 2h on the same scenarios (common random
numbers), at the spec's initial z.  Reported per parameter: the means and their spread over the batches, the
fraction of batches whose signs agree, the median relative error; per batch size: the cosine of pathwise and FD
vectors (and of the estimate and FD) on the same batch and the mean cosine between independent batches of each
(how reproducible a step direction is).  Where the mode switches make the objective piecewise, the FD at step h
measures the smoothed slope the optimizer actually meets; the pathwise derivative sees only the pieces (Suh et
al. 2022), the zeroth-order part of an estimator the slope smoothed at its σ.
"""

from __future__ import annotations

import itertools
import os
import time

import jax
import numpy as np

from hicjax.core.helpers import atomic_write, write_csv
from hicjax.sim.scenario import Batch
from hicjax.cycle import plan
from hicjax.cycle.batch import take
from hicjax.tuning.engines import batch_estimator, gradient_fn, over_batch, over_candidates, value_fn
from hicjax.tuning.tunespec import GROUP_ROLLOUTS, Tune


GRAD_CHUNK = 1024  # rollouts per compiled pathwise call on vmap: larger batches reuse the same program


def cosine(a, b) -> float:
    """The cosine of two vectors; NaN when either is zero."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    return float(a @ b / (na * nb)) if na > 0 and nb > 0 else float("nan")


def measure(tu: Tune, batches: list[int], repeats: int, h: float, strategy: str, log=print,
            keys: list[str] | None = None, partial: str | None = None,
            per_call: int = GROUP_ROLLOUTS) -> tuple[list, list]:
    """(per-batch rows, summary rows) for the parameters ``keys`` (default: all of the spec's; the pathwise
    gradient is always of all); on vmap the pathwise gradients run in chunks of GRAD_CHUNK rollouts and the
    FD's shifted values ⌊per_call / n⌋ candidates per compiled call, so batch sizes share their compiles.
    Rows: {n, repeat, key, pathwise, fd, pathwise_s, fd_s, nonfinite}."""
    grad_one = gradient_fn(tu, strategy=strategy)[0]
    estimate = batch_estimator(tu, strategy) if tu.estimator != "pathwise" else None
    f = value_fn(tu)
    pl = tu.plan()
    z0 = tu.z0()
    keys = keys or [p.key for p in tu.params]
    rows = []
    for n in batches:
        for r in range(repeats):
            b = pl.batch(n, tu.seed + 100 + r)
            t0 = time.perf_counter()
            chunks = [b] if strategy != "vmap" or n <= GRAD_CHUNK else [
                Batch(*take(b, np.arange(i, min(i + GRAD_CHUNK, n)))) for i in range(0, n, GRAD_CHUNK)]
            parts = [over_batch(grad_one, z0, c, strategy) for c in chunks]
            v, _, g = jax.tree_util.tree_map(lambda *x: np.concatenate(x), *parts)
            ok = np.isfinite(v)
            t_pw = time.perf_counter() - t0
            est = estimate(z0, b, r)[2] if estimate is not None else None
            t0 = time.perf_counter()
            shifted = [{**z0, k: plan.as_float(z0[k] + s * h)} for k in keys for s in (1.0, -1.0)]
            vals = [r_[0] for r_ in over_candidates(f, shifted, b, strategy, max(1, min(len(shifted), per_call // n)))]
            for i, k in enumerate(keys):
                fp, fm = vals[2 * i], vals[2 * i + 1]
                okk = ok & np.isfinite(fp) & np.isfinite(fm)
                rows.append({"n": n, "repeat": r, "key": k, "pathwise": float(np.mean(np.asarray(g[k])[okk])),
                             "estimate": float(est[k]) if est is not None else float("nan"),
                             "fd": float(np.mean((fp - fm)[okk]) / (2 * h)), "pathwise_s": t_pw,
                             "fd_s": (time.perf_counter() - t0) / len(keys), "nonfinite": int(np.sum(~okk))})
            log(f"batch {n}, repeat {r + 1}/{repeats}: pathwise {t_pw:.1f} s, FD {time.perf_counter() - t0:.1f} s")
            if partial:  # what is measured so far survives an interruption
                write_csv(partial, rows, list(rows[0]))
    summary = []
    for n in batches:
        sel = [x for x in rows if x["n"] == n]
        pw = np.array([[x["pathwise"] for x in sel if x["repeat"] == r] for r in range(repeats)])  # (R, P)
        fd = np.array([[x["fd"] for x in sel if x["repeat"] == r] for r in range(repeats)])
        es = np.array([[x["estimate"] for x in sel if x["repeat"] == r] for r in range(repeats)])
        pairs = list(itertools.combinations(range(repeats), 2))
        vec = {"n": n, "key": "(all)", "cos_pathwise_fd": float(np.nanmean([cosine(pw[r], fd[r]) for r in range(repeats)])),
               "cos_estimate_fd": float(np.nanmean([cosine(es[r], fd[r]) for r in range(repeats)])),
               "cos_between_batches_pathwise": float(np.nanmean([cosine(pw[a], pw[b]) for a, b in pairs])) if pairs else float("nan"),
               "cos_between_batches_fd": float(np.nanmean([cosine(fd[a], fd[b]) for a, b in pairs])) if pairs else float("nan")}
        summary.append(vec)
        for i, k in enumerate(keys):
            a, b = pw[:, i], fd[:, i]
            summary.append({"n": n, "key": k, "pathwise_mean": float(a.mean()), "pathwise_std": float(a.std(ddof=1)) if repeats > 1 else float("nan"),
                            "estimate_mean": float(es[:, i].mean()),
                            "fd_mean": float(b.mean()), "fd_std": float(b.std(ddof=1)) if repeats > 1 else float("nan"),
                            "sign_agree": float(np.mean(np.sign(a) == np.sign(b))),
                            "rel_err_median": float(np.median(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))})
    return rows, summary


def table(summary: list[dict]) -> str:
    lines = ["| batch | parameter | pathwise (mean ± sd) | estimate (mean) | FD (mean ± sd) | sign agree (pathwise) | "
             "median rel. error (pathwise) |", "|---|---|---|---|---|---|---|"]
    for s in summary:
        if s["key"] == "(all)":
            lines.append(f"| {s['n']} | **all**: cos(pathwise, FD) {s['cos_pathwise_fd']:.3f}, cos(estimate, FD) "
                         f"{s['cos_estimate_fd']:.3f}; cos between batches: pathwise "
                         f"{s['cos_between_batches_pathwise']:.3f}, FD {s['cos_between_batches_fd']:.3f} | | | | | |")
        else:
            lines.append(f"| {s['n']} | {s['key']} | {s['pathwise_mean']:.4g} ± {s['pathwise_std']:.2g} | "
                         f"{s['estimate_mean']:.4g} | {s['fd_mean']:.4g} ± {s['fd_std']:.2g} | {s['sign_agree']:.2f} | "
                         f"{s['rel_err_median']:.3g} |")
    return "\n".join(lines)


def run(tu: Tune, out: str, batches: list[int], repeats: int, h: float, strategy: str, log=print,
        keys: list[str] | None = None, per_call: int = GROUP_ROLLOUTS) -> list[dict]:
    os.makedirs(out, exist_ok=True)
    rows, summary = measure(tu, batches, repeats, h, strategy, log, keys, partial=os.path.join(out, "gradcheck.csv"),
                            per_call=per_call)
    write_csv(os.path.join(out, "gradcheck.csv"), rows, list(rows[0]))
    text = (f"Gradient quality of the batch-mean objective at the initial parameters (engine {tu.engine}, estimator "
            f"{tu.estimator}; central FD h = {h:g} in z; {repeats} independent batches per size):\n\n{table(summary)}\n")
    atomic_write(os.path.join(out, "gradcheck.md"), text)
    log(text)
    return summary
