"""Per-rollout metrics from a Trajectory (NumPy, on the host): ``METRICS`` names each with its unit and
definition (docs/metrics.md is written from it: ``python -m hicjax.metrics``).  Windows are the recording's,
``stride`` cycles of dt each."""

from __future__ import annotations

import numpy as np

from hicjax import modes, tank
from hicjax.statistics import mean_interval
from hicjax.config import Config
from hicjax.robot import TAU_RATE_STOP
from hicjax.rollout import Trajectory

# ISO/TS 15066:2016, Annex A, Table A.2: maximum permissible quasi-static contact forces by body region
# (transient contact may reach twice these): neck 150 N (the patient under the probe), hands and fingers 140 N
# (the doctor's hand against a link).
ISO_TS_15066_N = {"neck": 150.0, "hand": 140.0}
CONFOUND_S = 0.5  # [s] windows this close to guiding are not null-space events (the hand reaching for the probe)
PASSIVITY_TOL = 0.01  # [J] the integrator's own error expected on a constant-gain, fixed-set-point rollout

METRICS = {  # name: (unit, definition)
    "scan_force_mean": ("N", "mean measured ᴱf_z over the windows in scanning mode"),
    "scan_force_rms_err": ("N", "RMS of the measured ᴱf_z minus the target force over the scanning windows"),
    "scan_force_peak": ("N", "largest true ᴱf_z in any scanning window"),
    "force_peak": ("N", "largest true ᴱf_z (probe on the patient, along the probe axis) in any mode"),
    "time_over_force_limit": ("s", "time with the true ᴱf_z above scenario.force_limit, all modes"),
    "scan_progress": ("1", "task progress t_p / T at the end of the rollout"),
    "scan_complete": ("bool", "the scan reached its end, t_p = T"),
    "time_to_complete": ("s", "time at which t_p reached T; NaN when the scan did not complete"),
    "scan_tracking_err": ("m", "mean TCP position error ‖p − p_d‖ while scanning"),
    **{f"time_{m}": ("s", f"time in {m} mode") for m in modes.MODE_NAMES},
    "transitions": ("1", "number of mode changes (chattering shows here)"),
    "null_leakage": ("m", "null-space leakage into the main task: the largest TCP error beyond the compliant yield to "
                          "the external wrench's main-task part (trajectory field leak) in avoiding or contacting "
                          f"windows farther than {CONFOUND_S:g} s from guiding and without a hand on the probe, minus "
                          "its median while scanning; NaN without such a window (an event metric)"),
    "null_force_change": ("N", "largest |true ᴱf_z − its median while scanning| in the null-space event windows of "
                               "null_leakage; NaN without such a window"),
    "avoid_clearance": ("m", "least true distance of the doctor's hands to the arm while avoiding; NaN without avoiding"),
    "contact_force": ("N", "largest doctor–link contact force while contacting; NaN without contacting"),
    "contact_yield": ("rad", "range of x̃2 = q1 − x2d while contacting (how far the null space yields from its "
                             "set-point to the touch); NaN without contacting"),
    "link_force_peak": ("N", "largest doctor–link contact force"),
    "guiding_effort": ("N", "mean hand–probe coupling force while guiding; NaN without guiding"),
    "tau_rate_peak": ("N m/s", "largest one-cycle torque change of any joint divided by dt, max_j |Δτ_j| / dt"),
    "tau_rate_over": ("s", f"time in windows whose peak torque rate (sent) exceeds {TAU_RATE_STOP:g} N m/s"),
    "raw_rate_peak": ("N m/s", "largest rate of the law's own (raw) command of any joint, |Δτ_raw| / dt, before "
                               "the robot interface's rate limiter"),
    "would_stop": ("bool", f"the raw command's rate exceeded {TAU_RATE_STOP:g} N m/s on some joint in some cycle: "
                           "a real Panda without the rate limiter would have stopped (controller_torque_"
                           "discontinuity)"),
    "would_stop_cycles": ("1", "cycles in which the raw command's rate exceeded the limit"),
    "would_stop_time": ("s", "the time of the first such cycle's window (NaN when none)"),
    "would_stop_joint": ("1", "the joint (1–7) with the largest raw rate in that window (NaN when none)"),
    "dq_ratio_peak": ("1", "largest |q̇_j| / robot.dq_max_j (> 1: a joint-velocity limit excursion)"),
    "dq_over_time": ("s", "time in windows with some |q̇_j| above robot.dq_max_j"),
    "q_excursion": ("rad", "largest excursion of a joint beyond its range (0 when inside)"),
    "reflex_tau_ratio_peak": ("1", "largest |τ̂_e,j| / robot.reflex_tau_j of the estimated external joint torque "
                                   "(> 1: franka_ros's collision reflex would trigger; reported, not a failure)"),
    "reflex_tau_time": ("s", "time in windows with some |τ̂_e,j| above robot.reflex_tau_j"),
    "reflex_force_peak": ("N", "largest estimated external Cartesian force ‖F̂‖ at the TCP (from τ̂_e)"),
    "reflex_force_time": ("s", "time in windows with ‖F̂‖ above robot.reflex_force"),
    "iso_neck_margin": ("N", f"ISO/TS 15066 quasi-static limit of the neck ({ISO_TS_15066_N['neck']:g} N) minus the "
                             "largest true probe force on it (force_peak)"),
    "iso_hand_margin": ("N", f"ISO/TS 15066 quasi-static limit of the hand ({ISO_TS_15066_N['hand']:g} N) minus the "
                             "largest doctor–link contact force (link_force_peak)"),
    "transition_tau_jump": ("N m", "largest one-cycle torque change max_j |τ_j(k) − τ_j(k−1)| at a mode change"),
    "saturation_time": ("s", "time with a joint torque at its limit"),
    "passivity": ("J", "controller port: max_t [V_c(t) − V_c(0) + ∫ q̇ᵀτ_c dt], V_c = springs + tank, τ_c the "
                       "law's torque beyond its model compensation; ≤ 0 for a passive controller (docs/design.md §6)"),
    "passivity_loop": ("J", "closed loop: max_t [H(t) − H(0) − ∫ q̇ᵀτ_e dt], H = ½ q̇ᵀMq̇ + V_c with the law's "
                            "nominal model, so model mismatch shows (docs/design.md §6)"),
    "tank_min": ("J", "lowest tank energy; the gates keep it at tank.T_min or above (up to the robot interface's "
                      "changes of the command, which the tank pays ungated)"),
    "passive": ("bool", f"passivity ≤ {PASSIVITY_TOL:g} J (above the integrator's error, measured 0 on a "
                        "constant-gain, fixed-set-point rollout) and, with the tank on, the tank never below 0 (so "
                        "the storage stays nonnegative)"),
    "failed": ("bool", "a NaN/inf state or a joint beyond its limits by > 0.01 rad; the quality metrics are then "
                       "blank (NaN); the mode times, transitions and robot-interface events are kept"),
}
METRIC_NAMES = tuple(METRICS)
EVENTS = ("raw_rate_peak", "would_stop", "would_stop_cycles", "would_stop_time", "would_stop_joint", "dq_ratio_peak",
          "dq_over_time", "q_excursion", "reflex_tau_ratio_peak", "reflex_tau_time", "reflex_force_peak",
          "reflex_force_time", "transitions", *(f"time_{m}" for m in modes.MODE_NAMES))  # kept when a rollout fails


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


def null_events(mode: np.ndarray, grasp_force: np.ndarray, win: float) -> np.ndarray:
    """(T,) bool: the windows that are null-space events — avoiding and contacting, except those within
    CONFOUND_S of a guiding window (a hand reaching for or leaving the probe passes the arm) and those with a
    hand on the probe — from the windows' modes (T,) and hand–probe force (T,) [N] at window length win [s]."""
    guiding = mode == modes.GUIDING
    reach = int(np.ceil(CONFOUND_S / win))
    c = np.concatenate([[0], np.cumsum(guiding)])
    i = np.arange(mode.size)
    near_guiding = c[np.minimum(i + reach + 1, mode.size)] - c[np.maximum(i - reach, 0)] > 0
    return ((mode == modes.AVOIDING) | (mode == modes.CONTACTING)) & ~near_guiding & (grasp_force <= 0.0)


def null_leakage(mode: np.ndarray, leak: np.ndarray, grasp_force: np.ndarray, win: float) -> float:
    """The ``null_leakage`` metric [m]: the largest leak (T,) in the null-space events (``null_events``) minus
    its median while scanning (0 without scanning); NaN without an event."""
    event = null_events(mode, grasp_force, win)
    if not np.any(event):
        return float("nan")
    return float(np.max(leak[event]) - _masked(np.median, leak, mode == modes.SCANNING, empty=0.0))


def _robot_events(tr: Trajectory, cfg: Config, win: float) -> dict:
    """The robot-interface metrics: the raw command's rate, joint limits, collision-reflex thresholds."""
    raw = np.asarray(tr.raw_rate_peak)  # (T, 7)
    stops = np.asarray(tr.would_stop_cycles) > 0
    first = int(np.argmax(stops)) if np.any(stops) else None
    dq = np.asarray(tr.dq_peak) / np.asarray(cfg.robot.dq_max)
    tau_e = np.asarray(tr.tau_e_peak) / np.asarray(cfg.robot.reflex_tau)
    f_ext = np.asarray(tr.f_ext_peak)
    return {
        "raw_rate_peak": float(np.max(raw)), "would_stop": bool(np.any(stops)),
        "would_stop_cycles": int(np.sum(tr.would_stop_cycles)),
        "would_stop_time": float(tr.t[first]) if first is not None else float("nan"),
        "would_stop_joint": int(np.argmax(raw[first])) + 1 if first is not None else float("nan"),
        "dq_ratio_peak": float(np.max(dq)), "dq_over_time": float(np.sum(np.any(dq > 1.0, axis=1)) * win),
        "q_excursion": float(np.max(tr.q_excursion_peak)),
        "reflex_tau_ratio_peak": float(np.max(tau_e)),
        "reflex_tau_time": float(np.sum(np.any(tau_e > 1.0, axis=1)) * win),
        "reflex_force_peak": float(np.max(f_ext)),
        "reflex_force_time": float(np.sum(f_ext > cfg.robot.reflex_force) * win),
    }


def rollout_metrics(tr: Trajectory, cfg: Config, dt: float) -> dict:
    """Metrics of one rollout (Trajectory fields of shape (T, ...)) of config ``cfg`` at control period dt [s]."""
    stride, target_force, scan_T = cfg.run.stride, cfg.scenario.target_force, cfg.scenario.scan_T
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
        "scan_complete": bool(tr.t_p[-1] >= scan_T - 0.5 * dt),
        "time_to_complete": float(tr.t[np.argmax(tr.t_p >= scan_T - 0.5 * dt)]) if tr.t_p[-1] >= scan_T - 0.5 * dt
        else float("nan"),
        "scan_tracking_err": _masked(np.mean, err, scan),
    }
    for i, name in enumerate(modes.MODE_NAMES):
        out[f"time_{name}"] = float(np.sum(mode == i) * win)
    out["transitions"] = int(np.sum(tr.transitions))
    out["null_leakage"] = null_leakage(mode, np.asarray(tr.leak), np.asarray(tr.grasp_force), win)
    event = null_events(mode, np.asarray(tr.grasp_force), win)
    f_true = np.asarray(tr.f_contact)
    out["null_force_change"] = (float(np.max(np.abs(f_true[event] - _masked(np.median, f_true, scan, empty=0.0))))
                                if np.any(event) else float("nan"))
    out["avoid_clearance"] = _masked(np.min, np.asarray(tr.clearance), mode == modes.AVOIDING)
    out["contact_force"] = _masked(np.max, np.asarray(tr.link_force_peak), mode == modes.CONTACTING)
    out["contact_yield"] = _masked(np.ptp, np.asarray(tr.x2_err), mode == modes.CONTACTING)
    out["link_force_peak"] = float(np.max(tr.link_force_peak))
    out["guiding_effort"] = _masked(np.mean, np.asarray(tr.grasp_force), mode == modes.GUIDING)
    rate = np.asarray(tr.tau_rate_peak)
    out["tau_rate_peak"] = float(np.max(rate))
    out["tau_rate_over"] = float(np.sum(rate > TAU_RATE_STOP) * win)
    out["transition_tau_jump"] = float(np.max(tr.tau_jump_peak))
    out["saturation_time"] = float(np.sum(tr.sat_cycles) * dt)
    out["passivity"] = float(tank.passivity_measure(np.asarray(tr.V_c), -np.asarray(tr.W_c)))
    out["passivity_loop"] = float(tank.passivity_measure(np.asarray(tr.H), np.asarray(tr.E_port)))
    out["tank_min"] = float(np.min(tr.tank))
    out.update(_robot_events(tr, cfg, win))
    out["passive"] = bool(out["passivity"] <= PASSIVITY_TOL and (not cfg.tank.enabled or out["tank_min"] >= 0.0))
    out["iso_neck_margin"] = ISO_TS_15066_N["neck"] - out["force_peak"]
    out["iso_hand_margin"] = ISO_TS_15066_N["hand"] - out["link_force_peak"]
    nonfinite, limit = np.asarray(tr.nonfinite), np.asarray(tr.limit)
    bad = nonfinite | limit
    out["failed"] = bool(np.any(bad))
    if np.any(bad):
        i = int(np.argmax(bad))
        out["failure"] = f"{'NaN/inf state' if nonfinite[i] else 'joint limit'} at t = {float(tr.t[i]):.3f} s"
    else:
        out["failure"] = ""
    if out["failed"]:  # quality metrics of a diverged rollout are meaningless: blank them, keep the events
        for k in METRIC_NAMES:
            if k not in ("failed", *EVENTS):
                out[k] = float("nan")
    return out


def batch_metrics(traj: Trajectory, cfg: Config, dt: float) -> list[dict]:
    """Metrics of every rollout of a batch (Trajectory fields of shape (B, T, ...))."""
    n = np.asarray(traj.t).shape[0]
    return [rollout_metrics(Trajectory(*(np.asarray(x)[i] for x in traj)), cfg, dt) for i in range(n)]


def summarize(rows: list[dict]) -> dict:
    """``statistics.mean_interval`` of each metric over the rollouts that did not fail; NaNs (an event metric
    without its event, e.g. no scanning at all) are left out per metric."""
    ok = [r for r in rows if not r["failed"]]
    out = {"rollouts": len(rows), "failed": len(rows) - len(ok)}
    for k in METRIC_NAMES:
        if k != "failed":
            out[k] = mean_interval([r[k] for r in ok])
    return out


if __name__ == "__main__":
    print(reference_markdown(), end="")
