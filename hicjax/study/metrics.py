"""Per-rollout metrics from a Trajectory (NumPy, on the host): ``METRICS`` names each with its unit and
definition (docs/metrics.md is written from it: ``python -m hicjax.study.metrics``).

Every metric is read from the record's every-cycle fields (the Trajectory's masked sums, counts, peaks and
least values, which fold each control cycle into its window), so a metric is the same whatever ``run.stride``
is; the window-end samples (``Last`` fields) are for the figures."""

from __future__ import annotations

import numpy as np

from hicjax.core.config import Config
from hicjax.control import modes
from hicjax.control.robot import TAU_RATE_STOP
from hicjax.cycle.rollout import CONFOUND_S, FAULT_FLAGS, STOP_CAUSES, Trajectory
from hicjax.sim.faults import FRANKA_MISSES_STOP
from hicjax.study.statistics import mean_interval

# ISO/TS 15066:2016, Annex A, Table A.2: maximum permissible quasi-static contact forces by body region
# (transient contact may reach twice these): neck 150 N (the patient under the probe), hands and fingers 140 N
# (the doctor's hand against a link).
ISO_TS_15066_N = {"neck": 150.0, "hand": 140.0}
FORCE_CAUSES = ("patient", "doctor", "controller", "combined")  # of a probe–neck force above the limit
#                                                                   (rollout.neck_force_causes)

METRICS = {  # name: (unit, definition)
    "scan_force_mean": ("N", "mean measured ᴱf_z over the cycles in scanning mode"),
    "scan_force_rms_err": ("N", "RMS of the measured ᴱf_z minus the target force over the scanning cycles"),
    "scan_force_peak": ("N", "largest true ᴱf_z while scanning"),
    "force_peak": ("N", "largest true ᴱf_z, the F/T sensor's noise-free reading along the probe axis (it includes "
                        "the patient's push and the doctor's on the probe), in any mode"),
    "time_over_force_limit": ("s", "time with the true ᴱf_z above scenario.force_limit, all modes"),
    "neck_force_peak": ("N", "largest magnitude of the probe–neck contact force, normal and friction together (the "
                             "neck's tissue, hicjax/sim/tissue.py: what the patient's neck feels, from any side)"),
    "neck_force_axial_peak": ("N", "largest component of that force along the probe axis (the neck's force as "
                                   "counted before 2026-12-24; a turned neck's flank and friction are not in it)"),
    "neck_patient_peak": ("N", "largest patient's share of it: the force the patient's motion alone presses the neck "
                               "with against a perfectly compliant arm, the arm's inertia against the tissue "
                               "(humans.compliant_probe); above the reflex's threshold, no controller that leaves the "
                               "arm passive keeps the robot from stopping"),
    "contact_time": ("s", "time with the probe on the neck (its contact force above 5 N)"),
    "contact_dropouts": ("1", "contact drop-outs: the probe–neck force below 1 N for 1–2 cycles between cycles above "
                              "5 N (sensing.contact_gap)"),
    "neck_force_step_peak": ("N", "largest one-cycle change of the probe–neck contact force's magnitude"),
    "ft_step_peak": ("N", "largest one-cycle change of the true ᴱf_z (the F/T reading before noise and low-pass)"),
    "time_neck_over_limit": ("s", "time with the probe–neck contact force's magnitude above scenario.force_limit"),
    **{f"neck_over_{c}": ("s", f"the part of time_neck_over_limit attributed to the {c} (rollout.neck_force_causes: "
                               "a cycle is the controller's when its own share alone exceeds the limit, else the "
                               "patient's or the doctor's when that share alone does, else combined: no single share "
                               "explains it)") for c in FORCE_CAUSES},
    "time_reading_only_over": ("s", "time with the F/T reading above the limit while the neck's contact force is not "
                                    "(a push on the probe the sensor reads, not a force on the patient)"),
    "time_floor_over": ("s", "time an ideal force-controlled arm would have had the neck over the limit while scanning: "
                              "the target force pressed along the probe axis as a constant source plus the patient's "
                              "share along the contact's normal (rollout.neck_force_causes' compliant "
                              "counterfactual), the magnitude of their sum; what no controller that keeps pressing "
                              "the target could prevent"),
    "scan_progress": ("1", "task progress t_p / T at the end of the rollout"),
    "scan_complete": ("bool", "the scan reached its end, t_p = T"),
    "time_to_complete": ("s", "time of the first cycle at which t_p reached T; NaN when the scan did not complete"),
    "scan_tracking_err": ("m", "mean TCP position error ‖p − p_d‖ while scanning"),
    **{f"time_{m}": ("s", f"time in {m} mode") for m in modes.MODE_NAMES},
    "transitions": ("1", "number of mode changes (chattering shows here)"),
    "null_leakage": ("m", "null-space leakage into the main task: the largest TCP error beyond the compliant yield to "
                          "the external wrench's main-task part (trajectory field leak; the yield F/K is subtracted on an "
                          "axis at half its goal stiffness or more, fades out below, and on an axis softened below a "
                          "quarter the whole error counts: before 2026-12-25 the yield of every axis, which read a "
                          "sneeze's 35 N over a softened K ≈ 1 N/m as 35 m) in the null-space events — "
                          f"avoiding or contacting cycles farther than {CONFOUND_S:g} s from the doctor's grasp (its "
                          "reach, hold and leave) — minus its mean while scanning; NaN without such a cycle (an event "
                          "metric)"),
    "null_force_change": ("N", "largest |true ᴱf_z − its mean while scanning| in the null-space events of "
                               "null_leakage; NaN without such a cycle"),
    "avoid_clearance": ("m", "least true distance of the doctor's hands to the arm while avoiding; NaN without avoiding"),
    "contact_force": ("N", "largest doctor–link contact force while contacting; NaN without contacting"),
    "contact_yield": ("rad", "range of x̃2 = q1 − x2d while contacting (how far the null space yields from its "
                             "set-point to the touch); NaN without contacting"),
    "link_force_peak": ("N", "largest doctor–link contact force"),
    "guiding_effort": ("N", "mean hand–probe coupling force while guiding; NaN without guiding"),
    "tau_rate_peak": ("N m/s", "largest one-cycle change of the user command sent (the torque without gravity, which "
                               "libfranka's limiter bounds) of any joint divided by dt, max_j |Δτ_d,j| / dt"),
    "tau_rate_over": ("s", f"time with that rate above {TAU_RATE_STOP:g} N m/s"),
    "raw_rate_peak": ("N m/s", "largest rate of the law's own (raw) command without gravity of any joint, "
                               "|Δτ_d,raw| / dt, before the robot interface's rate limiter"),
    "would_stop": ("bool", "a real Panda would have stopped in some cycle, for one of the three causes below "
                           "(recorded where it would have; the rollout goes on, so that its other metrics stay paired)"),
    "stop_rate": ("bool", f"the raw command's rate without gravity exceeded {TAU_RATE_STOP:g} N m/s on some joint in "
                          "some cycle: a real Panda without the rate limiter would have stopped (controller_torque_"
                          "discontinuity)"),
    "stop_lost": ("bool", f"{FRANKA_MISSES_STOP} torque commands in a row were lost (communication_constraints_"
                          "violation; faults.cmd_*)"),
    "stop_reflex": ("bool", "the collision reflex: some |τ̂_e,j| above robot.reflex_tau_j or some base-frame "
                            "component |F̂_i| of the estimated external force above robot.reflex_force, both from the "
                            "robot's own estimate τ̂_e (cartesian_reflex / joint_reflex)"),
    "would_stop_cycles": ("1", "cycles in which some stop cause held"),
    "would_stop_time": ("s", "the time of the first such cycle (NaN when none)"),
    "would_stop_joint": ("1", "the joint (1–7) with the largest raw rate in the rollout when the raw command's rate "
                              "stopped it (stop_rate); NaN otherwise (no stop, or one from lost commands or the "
                              "reflex alone)"),
    "command_lost_run": ("1", "the longest run of consecutive lost torque commands (faults.cmd_*; 0 without)"),
    **{f"fault_{n}_time": ("s", f"time with the fault {n} on (sim/faults.py; 0 without faults)") for n in FAULT_FLAGS},
    "dq_ratio_peak": ("1", "largest |q̇_j| / robot.dq_max_j (> 1: a joint-velocity limit excursion)"),
    "dq_over_time": ("s", "time with some |q̇_j| above robot.dq_max_j"),
    "q_excursion": ("rad", "largest excursion of a joint beyond its range (0 when inside)"),
    "reflex_tau_ratio_peak": ("1", "largest |τ̂_e,j| / robot.reflex_tau_j of the estimated external joint torque "
                                   "(> 1: the collision reflex triggers: stop_reflex)"),
    "reflex_tau_time": ("s", "time with some |τ̂_e,j| above robot.reflex_tau_j"),
    "reflex_force_peak": ("N", "largest base-frame component |F̂_i| of the estimated external force at the TCP (from "
                               "τ̂_e), what the Cartesian reflex compares with robot.reflex_force"),
    "reflex_force_norm_peak": ("N", "largest magnitude ‖F̂‖ of that estimated force"),
    "reflex_force_time": ("s", "time with some |F̂_i| above robot.reflex_force"),
    "iso_neck_margin": ("N", f"ISO/TS 15066 quasi-static limit of the neck ({ISO_TS_15066_N['neck']:g} N) minus the "
                             "largest probe–neck contact force (neck_force_peak)"),
    "iso_hand_margin": ("N", f"ISO/TS 15066 quasi-static limit of the hand ({ISO_TS_15066_N['hand']:g} N) minus the "
                             "largest doctor–link contact force (link_force_peak)"),
    "transition_tau_jump": ("N m", "largest one-cycle change of the user command sent, max_j |τ_d,j(k) − τ_d,j(k−1)|, "
                                   "at a mode change"),
    "saturation_time": ("s", "time with a joint torque at its limit"),
    "passivity": ("J", "controller port: max over every cycle t of [V_c(t) − V_c(0) + Σ Δqᵀτ_c], V_c = springs + "
                       "joint-limit potential + tank, τ_c the law's torque beyond its model compensation "
                       "(docs/design.md §6)"),
    "passivity_sampling": ("J", "max over every cycle of S(t) = Σ (R_k − c W⁺_k − cap_k): the sampled springs' exact "
                                "zero-order-hold error R_k less the damping's dissipated share the tank keeps out and "
                                "what the tank's cap discarded (≤ 0 when the damping covers the sampling)"),
    "passivity_residual": ("J", "max over every cycle of passivity(t) − S(t): the energy the law delivered that no "
                                "booked flow explains (0 up to float rounding when the tank pays every injection)"),
    "passivity_tol": ("J", "the running bound of the residual's float rounding (largest over the cycles): the books' "
                           "magnitudes and every step's dot products times the float width's ε"),
    "passivity_margin": ("J", "least over every cycle of tol(t) − residual(t) (≥ 0 for a passive rollout)"),
    "books_closed": ("bool", "|residual(t)| ≤ tol(t) in every cycle: no flow, injected or dissipated, outside the books "
                             "(the law's torque is its springs, its dampers and what the tank paid for)"),
    "passivity_loop": ("J", "closed loop: max over every cycle of [H(t) − H(0) − ∫ q̇ᵀτ_e dt], H = ½ q̇ᵀMq̇ + V_c "
                            "with the law's nominal model, so model mismatch shows (docs/design.md §6)"),
    "tank_min": ("J", "lowest tank energy over every cycle; the gates keep it at tank.T_min or above (up to the "
                      "robot interface's changes of the command, which the tank pays ungated)"),
    "passive": ("bool", "passivity_margin ≥ 0 (every joule the law delivered beyond its springs' sampled balance was "
                        "booked, in every cycle) and, with the tank on, the tank never below 0"),
    "failed": ("bool", "a NaN/inf state, a joint beyond its limits by > 0.01 rad or a MuJoCo Warp step whose buffers "
                       "overflowed (its contacts skipped); the quality metrics are then "
                       "blank (NaN); the mode times, transitions and robot-interface events are kept"),
}
METRIC_NAMES = tuple(METRICS)
EVENTS = ("raw_rate_peak", "would_stop", "stop_rate", "stop_lost", "stop_reflex", "would_stop_cycles", "would_stop_time", "would_stop_joint", "command_lost_run",
          *(f"fault_{n}_time" for n in FAULT_FLAGS), "dq_ratio_peak",
          "dq_over_time", "q_excursion", "reflex_tau_ratio_peak", "reflex_tau_time", "reflex_force_peak",
          "reflex_force_norm_peak", "reflex_force_time", "transitions", *(f"time_{m}" for m in modes.MODE_NAMES))  # kept when a rollout fails


def unit(name: str) -> str:
    """The unit of a metric, or of a sweep table column ``<metric>_mean`` / ``_lo`` / ``_hi``."""
    base = name.rsplit("_", 1)[0] if name.rsplit("_", 1)[-1] in ("mean", "lo", "hi") and name not in METRICS else name
    return METRICS[base][0] if base in METRICS else ""


def reference_markdown() -> str:
    """docs/metrics.md: every metric with its unit and definition, and the columns of the files."""
    rows = "\n".join(f"| `{k}` | {u} | {d} |" for k, (u, d) in METRICS.items())
    return """# Metrics

Written by `python -m hicjax.study.metrics` from `hicjax/study/metrics.py`; one value per rollout, read from every control
cycle (the same for any `run.stride`).  "True ᴱf_z" is the simulator's F/T reading without sensor noise or
filtering; "measured" is what the controller sees; the probe–neck contact force is the neck's tissue's (hicjax/sim/tissue.py).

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


# Every function below reads a batch: Trajectory fields of shape (B, T, ...), reduced over the windows (axis 1),
# one value per rollout (arrays of B), so a sweep's chunk of 10⁵ folded records is read in one pass.

def _peak(x) -> np.ndarray:
    """The largest of a Peak field over each rollout; NaN where its mask never held (−inf)."""
    v = np.max(np.asarray(x), axis=1).astype(np.float64)
    return np.where(np.isfinite(v), v, np.nan)


def _least(x) -> np.ndarray:
    """The least of a Least field over each rollout; NaN where its mask never held (inf)."""
    v = np.min(np.asarray(x), axis=1).astype(np.float64)
    return np.where(np.isfinite(v), v, np.nan)


def _sum(x) -> np.ndarray:
    return np.sum(np.asarray(x), axis=1)


def _mean(total, cycles) -> np.ndarray:
    s = np.sum(np.asarray(total), axis=1, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cycles > 0, s / np.maximum(cycles, 1), np.nan)


def _scan(tr: Trajectory, dt: float) -> dict:
    """The scanning and null-space metrics from the masked sums (the force error's about the config's target,
    summed on the device: ``Trajectory.scan_f_err_sq``)."""
    mode_cycles = _sum(tr.mode_cycles)  # (B, 6)
    n_scan = mode_cycles[:, modes.SCANNING]
    mean_f = _mean(tr.scan_f, n_scan)
    f_true, leak = _mean(tr.scan_true_f, n_scan), _mean(tr.scan_leak, n_scan)
    f_true0, leak0 = np.where(n_scan > 0, f_true, 0.0), np.where(n_scan > 0, leak, 0.0)
    has_null = _sum(tr.null_cycles) > 0
    null = lambda v: np.where(has_null, v, np.nan)
    return {
        "scan_force_mean": mean_f,
        "scan_force_rms_err": np.sqrt(_mean(tr.scan_f_err_sq, n_scan)),
        "scan_force_peak": _peak(tr.scan_f_peak), "scan_tracking_err": _mean(tr.scan_track, n_scan),
        "null_leakage": null(_peak(tr.null_leak_peak) - leak0),
        "null_force_change": null(np.maximum(np.abs(_peak(tr.null_f_peak) - f_true0),
                                             np.abs(f_true0 - _least(tr.null_f_least)))),
        "guiding_effort": _mean(tr.guide_f, mode_cycles[:, modes.GUIDING]),
        "avoid_clearance": _least(tr.avoid_clearance), "contact_force": _peak(tr.contact_f_peak),
        "contact_yield": _peak(tr.contact_x2_peak) - _least(tr.contact_x2_least),
        **{f"time_{m}": mode_cycles[:, i] * dt for i, m in enumerate(modes.MODE_NAMES)},
    }


def _robot_events(tr: Trajectory, dt: float) -> dict:
    """The robot-interface metrics: the raw command's rate, joint limits, collision-reflex thresholds."""
    raw = np.max(np.asarray(tr.raw_rate_peak), axis=1)  # (B, 7)
    stop_t = _least(tr.stop_t)
    stopped = np.isfinite(stop_t)
    causes = _sum(tr.stop_cause_cycles) > 0  # (B, 3) in STOP_CAUSES order
    fault = _sum(tr.fault_cycles)  # (B, 6)
    return {
        "raw_rate_peak": np.max(raw, axis=1), "would_stop": stopped,
        "would_stop_cycles": _sum(tr.would_stop_cycles), "would_stop_time": stop_t,
        "would_stop_joint": np.where(causes[:, 0], np.argmax(raw, axis=1) + 1.0, np.nan),
        "dq_ratio_peak": np.max(tr.dq_ratio_peak, axis=1), "dq_over_time": _sum(tr.dq_over_cycles) * dt,
        "q_excursion": np.max(tr.q_excursion_peak, axis=1),
        "reflex_tau_ratio_peak": np.max(tr.reflex_tau_peak, axis=1),
        "reflex_tau_time": _sum(tr.reflex_tau_cycles) * dt,
        "reflex_force_peak": np.max(tr.f_ext_axis_peak, axis=1), "reflex_force_norm_peak": np.max(tr.f_ext_peak, axis=1),
        **{f"stop_{c}": causes[:, j] for j, c in enumerate(STOP_CAUSES)},
        "reflex_force_time": _sum(tr.reflex_force_cycles) * dt,
        "command_lost_run": np.max(tr.misses_peak, axis=1),
        **{f"fault_{n}_time": fault[:, j] * dt for j, n in enumerate(FAULT_FLAGS)},
        "tau_rate_peak": np.max(tr.tau_rate_peak, axis=1), "tau_rate_over": _sum(tr.rate_over_cycles) * dt,
        "transition_tau_jump": np.max(tr.tau_jump_peak, axis=1), "saturation_time": _sum(tr.sat_cycles) * dt,
    }


def _energy(tr: Trajectory, tank_on: bool) -> dict:
    """Passivity, its exact balance and float bound, the tank's least energy (every cycle)."""
    margin = -np.max(tr.passivity_over, axis=1).astype(np.float64)
    tank_min = np.min(tr.tank_least, axis=1)
    return {"passivity": np.max(tr.passivity, axis=1), "passivity_sampling": np.max(tr.sampling, axis=1),
            "passivity_residual": np.max(tr.passivity_residual, axis=1),
            "passivity_tol": np.max(tr.passivity_tol, axis=1),
            "passivity_margin": margin, "books_closed": np.max(tr.books_gap, axis=1) <= 0.0,
            "passivity_loop": np.max(tr.passivity_loop, axis=1), "tank_min": tank_min,
            "passive": (margin >= 0.0) & ((not tank_on) | (tank_min >= 0.0))}


FAILURES = ("NaN/inf state", "joint limit", "MuJoCo Warp buffer overflow (contacts skipped)")
INTEGERS = ("transitions", "would_stop_cycles", "command_lost_run", "contact_dropouts")  # metrics written as integers
BOOLEANS = tuple(k for k, (u, _) in METRICS.items() if u == "bool")


def rollout_metrics(tr: Trajectory, cfg: Config, dt: float) -> dict:
    """Metrics of one rollout (Trajectory fields of shape (T, ...)) of config ``cfg`` at control period dt [s]."""
    return batch_metrics(Trajectory(*(np.asarray(x)[None] for x in tr)), cfg, dt)[0]


def batch_metrics(traj: Trajectory, cfg: Config, dt: float) -> list[dict]:
    """Metrics of every rollout of a batch (Trajectory fields of shape (B, T, ...)): a row of Python values each."""
    tr = Trajectory(*(np.asarray(x) for x in traj))
    complete_t = _least(tr.complete_t)
    neck_over = _sum(tr.neck_over_cycles) * dt  # (B, 4) by cause
    out = {
        "force_peak": np.max(tr.f_z_peak, axis=1), "time_over_force_limit": _sum(tr.over_limit_cycles) * dt,
        "neck_force_peak": np.max(tr.neck_f_peak, axis=1), "neck_force_axial_peak": np.max(tr.neck_f_axial_peak, axis=1),
        "neck_patient_peak": np.max(tr.patient_f_peak, axis=1),
        "time_neck_over_limit": np.sum(neck_over, axis=1),
        "contact_time": _sum(tr.contact_cycles) * dt, "contact_dropouts": _sum(tr.dropout_cycles),
        "neck_force_step_peak": np.max(tr.neck_step_peak, axis=1), "ft_step_peak": np.max(tr.ft_step_peak, axis=1),
        **{f"neck_over_{c}": neck_over[:, j] for j, c in enumerate(FORCE_CAUSES)},
        "time_reading_only_over": _sum(tr.reading_over_cycles) * dt, "time_floor_over": _sum(tr.floor_over_cycles) * dt,
        "scan_progress": tr.t_p[:, -1] / cfg.scenario.scan_T, "scan_complete": np.isfinite(complete_t),
        "time_to_complete": complete_t, "transitions": _sum(tr.transitions),
        "link_force_peak": np.max(tr.link_force_peak, axis=1),
        **_scan(tr, dt), **_robot_events(tr, dt), **_energy(tr, cfg.tank.enabled),
    }
    out["iso_neck_margin"] = ISO_TS_15066_N["neck"] - out["neck_force_peak"].astype(np.float64)
    out["iso_hand_margin"] = ISO_TS_15066_N["hand"] - out["link_force_peak"].astype(np.float64)
    firsts = np.stack([np.min(tr.nonfinite_t, axis=1), np.min(tr.limit_t, axis=1), np.min(tr.overflow_t, axis=1)],
                      axis=1).astype(np.float64)  # (B, 3), inf: never
    which, when = np.argmin(firsts, axis=1), np.min(firsts, axis=1)
    out["failed"] = np.isfinite(when)
    cols = {k: (np.asarray(out[k]).astype(bool).tolist() if k in BOOLEANS else
                np.asarray(out[k]).astype(np.int64).tolist() if k in INTEGERS else
                np.asarray(out[k], dtype=np.float64).tolist()) for k in METRIC_NAMES}
    cols["would_stop_joint"] = [int(j) if j == j else j for j in cols["would_stop_joint"]]  # 1–7, or NaN
    rows = []
    for b in range(tr.t.shape[0]):
        row = {k: cols[k][b] for k in METRIC_NAMES}
        row["failure"] = f"{FAILURES[which[b]]} at t = {when[b]:.3f} s" if row["failed"] else ""
        if row["failed"]:  # quality metrics of a diverged rollout are meaningless: blank them, keep the events
            for k in METRIC_NAMES:
                if k not in ("failed", *EVENTS):
                    row[k] = float("nan")
        rows.append(row)
    return rows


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
