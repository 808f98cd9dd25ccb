"""Per-rollout metrics from a Trajectory (NumPy, on the host): ``METRICS`` names each with its unit and
definition (docs/metrics.md is written from it: ``python -m hicjax.metrics``).  Windows are the recording's,
``stride`` cycles of dt each."""

from __future__ import annotations

import numpy as np

from hicjax import modes, tank
from hicjax.rollout import Trajectory

TAU_RATE_LIMIT = 1000.0  # [N m/s], Franka's torque-rate limit per joint

METRICS = {  # name: (unit, definition)
    "scan_force_mean": ("N", "mean measured ᴱf_z over the windows in scanning mode"),
    "scan_force_rms_err": ("N", "RMS of the measured ᴱf_z minus the target force over the scanning windows"),
    "scan_force_peak": ("N", "largest true ᴱf_z in any scanning window"),
    "force_peak": ("N", "largest true ᴱf_z (probe on the patient, along the probe axis) in any mode"),
    "time_over_force_limit": ("s", "time with the true ᴱf_z above scenario.force_limit, all modes"),
    "scan_progress": ("1", "task progress t_p / T at the end of the rollout"),
    "scan_tracking_err": ("m", "mean TCP position error ‖p − p_d‖ while scanning"),
    **{f"time_{m}": ("s", f"time in {m} mode") for m in modes.MODE_NAMES},
    "transitions": ("1", "number of mode changes (chattering shows here)"),
    "null_disturbance": ("m", "largest ‖p − p_d‖ during avoiding or contacting, minus the median while scanning; "
                              "0 without such an event"),
    "link_force_peak": ("N", "largest doctor–link contact force"),
    "guiding_effort": ("N", "mean hand–probe coupling force while guiding; 0 without guiding"),
    "tau_rate_peak": ("N m/s", "largest one-cycle torque change of any joint divided by dt, max_j |Δτ_j| / dt"),
    "tau_rate_over": ("s", f"time in windows whose peak torque rate exceeds {TAU_RATE_LIMIT:g} N m/s"),
    "transition_tau_jump": ("N m", "largest one-cycle torque change max_j |τ_j(k) − τ_j(k−1)| at a mode change"),
    "saturation_time": ("s", "time with a joint torque at its limit"),
    "passivity": ("J", "max_t [H(t) − H(0) − ∫ q̇ᵀτ_e dt], ≤ 0 for a passive rollout (docs/design.md §5)"),
    "failed": ("bool", "a NaN/inf state or a joint beyond its limits by > 0.01 rad; the other metrics are then "
                       "blank (NaN), except the mode times and transitions"),
}
METRIC_NAMES = tuple(METRICS)


def unit(name: str) -> str:
    """The unit of a metric, or of a sweep table column ``<metric>_mean`` / ``_lo`` / ``_hi``."""
    base = name.rsplit("_", 1)[0] if name.rsplit("_", 1)[-1] in ("mean", "lo", "hi") and name not in METRICS else name
    return METRICS[base][0] if base in METRICS else ""


def reference_markdown() -> str:
    """docs/metrics.md: every metric with its unit and definition, and the columns of the files."""
    rows = "\n".join(f"| `{k}` | {u} | {d} |" for k, (u, d) in METRICS.items())
    return """# Metrics

Written by `python -m hicjax.metrics` from `hicjax/metrics.py`; one value per rollout.  "True ᴱf_z" is the
simulator's probe force without sensor noise or filtering; "measured" is what the controller sees.

| metric | unit | definition |
|---|---|---|
{rows}
| `failure` | text | what failed first and when (empty when nothing failed) |

Files: `metrics.csv` (hicjax run) and `rollouts.csv` (hicjax sweep) have one row per rollout: `rollout`,
`seed`, the sweep's axis values (sweeps: `point`), then the metrics above.  `points.csv` (hicjax sweep) has
one row per point: its axis values, `rollouts`, `failed`, and for every metric `<metric>_mean`, `<metric>_lo`
and `<metric>_hi` (mean and Student-t 95 % interval over the rollouts that did not fail), in the metric's
unit.  `summary.json` holds n, mean, std, min, max and the interval of every metric.
""".replace("{rows}", rows)


def _masked(fn, x, mask, empty=np.nan):
    return float(fn(x[mask])) if np.any(mask) else empty


def rollout_metrics(tr: Trajectory, *, dt: float, stride: int, target_force: float, scan_T: float) -> dict:
    """Metrics of one rollout (Trajectory fields of shape (T, ...))."""
    win = dt * stride
    mode = np.asarray(tr.mode)
    scan = mode == modes.SCANNING
    err = np.linalg.norm(np.asarray(tr.p) - np.asarray(tr.p_d), axis=-1)
    f_z = np.asarray(tr.f_z)
    out = {
        "scan_force_mean": _masked(np.mean, f_z, scan),
        "scan_force_rms_err": _masked(lambda x: np.sqrt(np.mean((x - target_force) ** 2)), f_z, scan),
        "scan_force_peak": _masked(np.max, np.asarray(tr.f_z_peak), scan),
        "force_peak": float(np.max(tr.f_z_peak)),
        "time_over_force_limit": float(np.sum(tr.over_limit_cycles) * dt),
        "scan_progress": float(tr.t_p[-1] / scan_T),
        "scan_tracking_err": _masked(np.mean, err, scan),
    }
    for i, name in enumerate(modes.MODE_NAMES):
        out[f"time_{name}"] = float(np.sum(mode == i) * win)
    out["transitions"] = int(np.sum(tr.transitions))
    null = (mode == modes.AVOIDING) | (mode == modes.CONTACTING)
    base = _masked(np.median, err, scan, empty=0.0)
    out["null_disturbance"] = _masked(np.max, err, null, empty=0.0) - base if np.any(null) else 0.0
    out["link_force_peak"] = float(np.max(tr.link_force_peak))
    out["guiding_effort"] = _masked(np.mean, np.asarray(tr.grasp_force), mode == modes.GUIDING, empty=0.0)
    rate = np.asarray(tr.tau_rate_peak)
    out["tau_rate_peak"] = float(np.max(rate))
    out["tau_rate_over"] = float(np.sum(rate > TAU_RATE_LIMIT) * win)
    out["transition_tau_jump"] = float(np.max(tr.tau_jump_peak))
    out["saturation_time"] = float(np.sum(tr.sat_cycles) * dt)
    out["passivity"] = float(tank.passivity_measure(np.asarray(tr.H), np.asarray(tr.E_port)))
    nonfinite, limit = np.asarray(tr.nonfinite), np.asarray(tr.limit)
    bad = nonfinite | limit
    out["failed"] = bool(np.any(bad))
    if np.any(bad):
        i = int(np.argmax(bad))
        out["failure"] = f"{'NaN/inf state' if nonfinite[i] else 'joint limit'} at t = {float(tr.t[i]):.3f} s"
    else:
        out["failure"] = ""
    if out["failed"]:  # metrics of a diverged rollout are meaningless: keep the flag, blank the numbers
        for k in METRIC_NAMES:
            if k != "failed" and not k.startswith("time_") and k != "transitions":
                out[k] = float("nan")
    return out


def batch_metrics(traj: Trajectory, **kw) -> list[dict]:
    """Metrics of every rollout of a batch (Trajectory fields of shape (B, T, ...))."""
    n = np.asarray(traj.t).shape[0]
    return [rollout_metrics(Trajectory(*(np.asarray(x)[i] for x in traj)), **kw) for i in range(n)]


# Student-t 97.5 % quantiles for 1..30 degrees of freedom (standard tables)
_T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131,
         2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(df: int) -> float:
    """The 97.5 % quantile of Student's t with df degrees of freedom (table to 30, then the first
    Cornish-Fisher correction of the normal quantile, within 1e-3)."""
    if df <= len(_T975):
        return _T975[df - 1]
    z = 1.959964
    return z + (z ** 3 + z) / (4 * df)


def stats(x) -> dict:
    """n, mean, std, min, max and the 95 % confidence interval of the mean (Student t) of the finite
    values of x; {"n": 0} when there are none."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0}
    sd = float(x.std(ddof=1)) if x.size > 1 else 0.0
    half = t975(x.size - 1) * sd / np.sqrt(x.size) if x.size > 1 else float("nan")
    return {"n": int(x.size), "mean": float(x.mean()), "std": sd, "min": float(x.min()), "max": float(x.max()),
            "ci95": [float(x.mean() - half), float(x.mean() + half)]}


def summarize(rows: list[dict]) -> dict:
    """``stats`` of each metric over the rollouts that did not fail; NaNs (e.g. no scanning at all) are
    left out per metric."""
    ok = [r for r in rows if not r["failed"]]
    out = {"rollouts": len(rows), "failed": len(rows) - len(ok)}
    for k in METRIC_NAMES:
        if k != "failed":
            out[k] = stats([r[k] for r in ok])
    return out


if __name__ == "__main__":
    print(reference_markdown(), end="")
