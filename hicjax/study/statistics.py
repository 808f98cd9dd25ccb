"""Statistics of rollout metrics (scipy.stats): the interval of a mean, paired comparisons of variants run on
common random numbers, and event metrics that exist only in the rollouts where their event happened.

Conventions: a metric value is NaN where it does not exist (a failed rollout's quality metrics; an event
metric of a rollout without the event) and is left out; a paired comparison uses the rollouts where both
variants have a value, so one variant's failure removes that scenario from the other's side too, and failures
themselves are compared as the paired 0/1 metric ``failed`` over all rollouts.
"""

from __future__ import annotations

import numpy as np
from scipy import stats as st


def _t_half(sd: float, n: int, alpha: float = 0.05) -> float:
    return float(st.t.ppf(1.0 - alpha / 2.0, n - 1) * sd / np.sqrt(n)) if n > 1 else float("nan")


def mean_interval(x) -> dict:
    """n, mean, std, min, max and the Student-t 95 % interval of the mean over the finite values of x;
    {"n": 0} when there are none."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0}
    sd = float(x.std(ddof=1)) if x.size > 1 else 0.0
    half = _t_half(sd, x.size)
    return {"n": int(x.size), "mean": float(x.mean()), "std": sd, "min": float(x.min()), "max": float(x.max()),
            "ci95": [float(x.mean() - half), float(x.mean() + half)]}


def paired(base, other, alpha: float = 0.05) -> dict:
    """The paired difference other − base over the items where both are finite: n, mean, its Student-t
    (1 − alpha) interval (the paired t-test's; ``ci95`` at the default alpha 0.05), the effect size d_z = mean / sd
    of the differences, the two-sided p value, and whether the interval excludes zero.  {"n": k} with k < 2
    when there are too few pairs."""
    a, b = np.asarray(base, dtype=float), np.asarray(other, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = b[ok] - a[ok]
    if d.size < 2:
        return {"n": int(d.size)}
    sd = float(d.std(ddof=1))
    mean = float(d.mean())
    if sd == 0.0:  # identical up to a constant shift: the interval is the point
        return {"n": int(d.size), "mean": mean, "ci95": [mean, mean], "d_z": float("inf") * np.sign(mean) if mean else 0.0,
                "p": 0.0 if mean else 1.0, "excludes_zero": bool(mean != 0.0)}
    half = _t_half(sd, d.size, alpha)
    p = float(st.ttest_rel(b[ok], a[ok]).pvalue)
    lo, hi = mean - half, mean + half
    return {"n": int(d.size), "mean": mean, "ci95": [lo, hi], "d_z": mean / sd, "p": p,
            "excludes_zero": bool(lo > 0.0 or hi < 0.0)}


def paired_events(base, other) -> dict:
    """Paired 0/1 events (n,) of two candidates on the same scenarios: the discordant pairs (scenarios with the
    event only under ``base``, only under ``other``) and McNemar's exact two-sided p value (a binomial test of
    the discordant pairs against 1/2); p = 1 without discordant pairs."""
    a, b = np.asarray(base) > 0, np.asarray(other) > 0
    only_base, only_other = int(np.sum(a & ~b)), int(np.sum(b & ~a))
    k = only_base + only_other
    p = float(st.binomtest(only_other, k, 0.5).pvalue) if k else 1.0
    return {"only_base": only_base, "only_other": only_other, "p": p}



def holm(p) -> np.ndarray:
    """Holm's step-down adjusted p values of m simultaneous tests (m,): the k-th smallest p times (m − k + 1),
    made monotone and capped at 1; a test is rejected at family-wise level α where its adjusted p < α.  NaN
    (a comparison that could not be made) stays NaN and does not count in m."""
    p = np.asarray(p, dtype=float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(np.isfinite(p))
    m = ok.size
    order = ok[np.argsort(p[ok], kind="stable")]
    running = 0.0
    for k, i in enumerate(order):
        running = max(running, min(1.0, (m - k) * p[i]))
        out[i] = running
    return out
