"""Per-rollout metrics from a Trajectory (NumPy, on the host).

Each metric, with w the recording windows (stride cycles of dt each, length Δ = stride·dt):
  scan_force_mean       mean ᴱf_z over the windows in scanning mode [N]
  scan_force_rms_err    RMS of ᴱf_z − target force over the scanning windows [N]
  scan_force_peak       largest true ᴱf_z in any scanning window [N]
  force_peak            largest true ᴱf_z overall [N]
  time_over_force_limit time with the true ᴱf_z above the safety limit, all modes [s]
  scan_progress         t_p / T at the end
  scan_tracking_err     mean TCP position error ‖p − p_d‖ while scanning [m]
  time_<mode>           time in each of the six modes [s]
  transitions           number of mode changes (chattering shows here)
  null_disturbance      largest ‖p − p_d‖ during avoiding or contacting, minus the median while scanning [m]
  link_force_peak       largest doctor–link force [N]
  guiding_effort        mean hand–probe coupling force while guiding [N]
  tau_rate_peak         largest |τ̇| [N m/s]; tau_rate_over: time with |τ̇| > 1000 N m/s in its window [s]
  transition_tau_jump   largest one-cycle torque change max_j |τ_j(k) − τ_j(k−1)| at a mode change [N m]
  saturation_time       time with a saturated joint torque [s]
  passivity             max_t [H(t) − H(0) − ∫ q̇ᵀτ_e] [J] (≤ 0 for a passive rollout)
  failed, failure       a NaN/inf state or a joint beyond its limits, and which (first one)
"""

from __future__ import annotations

import numpy as np

from hicjax import modes, tank
from hicjax.rollout import Trajectory

TAU_RATE_LIMIT = 1000.0  # [N m/s], Franka's torque-rate limit per joint

METRIC_NAMES = (
    "scan_force_mean", "scan_force_rms_err", "scan_force_peak", "force_peak", "time_over_force_limit",
    "scan_progress", "scan_tracking_err", *(f"time_{m}" for m in modes.MODE_NAMES), "transitions",
    "null_disturbance", "link_force_peak", "guiding_effort", "tau_rate_peak", "tau_rate_over", "transition_tau_jump",
    "saturation_time",
    "passivity", "failed",
)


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
