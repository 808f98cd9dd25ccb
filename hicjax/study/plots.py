"""Figures: the paper's per-rollout plots (experiments 1 and 2) and batch histograms.  Host-side only."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hicjax.control import modes
from hicjax.cycle.rollout import FAULT_FLAGS

MODE_COLORS = ("#b7e4b0", "#f4a6a6", "#fbe29a", "#a9c8f5", "#f7c6e0", "#c9b3f0")  # waiting green, scanning red,
# recovery yellow, guiding blue (as in the paper's Fig. of experiment 1), avoiding pink, contacting purple


def _mode_bands(ax, t, mode):
    start = 0
    for i in range(1, len(mode) + 1):
        if i == len(mode) or mode[i] != mode[start]:
            ax.axvspan(t[start], t[min(i, len(t) - 1)], color=MODE_COLORS[mode[start]], alpha=0.5, lw=0)
            start = i


def rollout_figure(tr, path: str, kind: str = "experiment1", title: str = "", target_force: float = 10.0,
                   force_limit: float = 20.0) -> None:
    """One rollout (Trajectory fields of shape (T, ...)) as the paper's figure of experiment 1 or 2, the force's
    target and limit [N] drawn."""
    t, mode = np.asarray(tr.t), np.asarray(tr.mode)
    a = np.asarray(tr.a)
    err = np.linalg.norm(np.asarray(tr.x1_err)[:, :3], axis=1)
    if kind == "experiment1":
        rows = [("$a_h$", a[:, 0]), ("$a_p$", a[:, 1]), ("$a_f$", a[:, 2]), ("$k_{d1}$ [N/m]", np.asarray(tr.K1)[:, 0]),
                (r"$\|\tilde x_1\|$ [m]", err), ("$x_{1d}$ [m]", np.asarray(tr.p_d)), ("$^Ef_z$ [N]", np.asarray(tr.f_z))]
    else:  # the paper's experiment-2 rows, with q1 against x2d and the hands' clearance to the arm
        q1 = np.asarray(tr.q1)
        rows = [(r"$\|\tilde x_1\|$ [m]", err), ("$^Ef_z$ [N]", np.asarray(tr.f_z)), ("$k_{d2}$ [N m/rad]", np.asarray(tr.K2)),
                ("$a_n$", a[:, 3]), ("$a_b$", a[:, 4]),
                ("$q_1$, $x_{2d}$ [rad]", np.stack([q1, q1 - np.asarray(tr.x2_err)], axis=1)),
                ("clearance [m]", np.minimum(np.asarray(tr.clearance), 0.5))]
    faults = np.asarray(getattr(tr, "fault_cycles", np.zeros((len(t), 0)))) > 0
    n_rows = len(rows) + bool(faults.any())
    fig, axes = plt.subplots(n_rows, 1, figsize=(7, 1.25 * n_rows + 1.1), sharex=True)
    if faults.any():  # the faults' windows, one line each (the flags of rollout.FAULT_FLAGS)
        ax = axes[-1]
        for j, name in enumerate(FAULT_FLAGS):
            ax.fill_between(t, j - 0.4, j + 0.4, where=faults[:, j], color="k", step="post", lw=0)
        ax.set_yticks(range(len(FAULT_FLAGS)), [n.replace("_", " ") for n in FAULT_FLAGS], fontsize=6)
        ax.set_ylim(-0.6, len(FAULT_FLAGS) - 0.4)
        ax.set_ylabel("faults", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax, (label, y) in zip(axes, rows):
        _mode_bands(ax, t, mode)
        ax.plot(t, y, lw=1)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        if label.startswith("$^Ef_z$"):  # the scan's target force and the patient's force limit
            ax.axhline(target_force, color="k", lw=0.6, ls=":")
            ax.axhline(force_limit, color="r", lw=0.6, ls="--")
    axes[-1].set_xlabel("t [s]")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c, alpha=0.5) for c in MODE_COLORS]
    if title:
        fig.suptitle(title, y=0.995, fontsize=9)
    # the mode legend in its own band under the title, not over it or the data
    fig.legend(handles, modes.MODE_NAMES, loc="upper center", bbox_to_anchor=(0.5, 0.965), ncol=6, fontsize=7,
               frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def histograms(rows: list[dict], path: str, names=("scan_force_mean", "force_peak", "scan_tracking_err",
                                                    "transitions", "null_leakage", "tau_rate_peak",
                                                    "link_force_peak", "passivity")) -> None:
    """Histograms of key metrics over a batch (rows from metrics.batch_metrics)."""
    fig, axes = plt.subplots(2, (len(names) + 1) // 2, figsize=(11, 4.5))
    for ax, name in zip(axes.ravel(), names):
        x = np.array([r[name] for r in rows], dtype=float)
        x = x[np.isfinite(x)]
        if x.size:
            ax.hist(x, bins=min(20, max(5, x.size // 2)), color="#4477aa")
        ax.set_title(name, fontsize=8)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _axis_coords(values: list, axis: list) -> tuple[np.ndarray, list[str] | None]:
    """Points' values on one axis as x coordinates: numbers as they are; anything else (names, flags,
    vectors) as the value's position on the axis, with the axis values as tick labels."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis):
        return np.asarray(values, dtype=float), None
    names = [str(v) for v in axis]
    return np.array([names.index(str(v)) for v in values], dtype=float), names


def sweep_figure(axes: dict, table: list[dict], objective: dict, path: str,
                 extra=("scan_force_mean", "force_peak", "scan_tracking_err")) -> None:
    """One axis: the objective and a few metrics against it with 95 % intervals; two axes: a heatmap of
    the objective; more: small multiples of the objective against each axis (every point a dot)."""
    keys = list(axes)
    obj = objective["metric"]
    mean = lambda m: np.array([r[f"{m}_mean"] for r in table], dtype=float)
    err = lambda m: np.abs(np.array([[r[f"{m}_lo"] for r in table], [r[f"{m}_hi"] for r in table]], dtype=float)
                           - mean(m))
    if len(keys) == 1:
        names = [obj] + [m for m in extra if m != obj]
        fig, axs = plt.subplots(1, len(names), figsize=(3.2 * len(names), 3.0))
        x, labels = _axis_coords([r[keys[0]] for r in table], axes[keys[0]])
        for ax, m in zip(axs, names):
            ax.errorbar(x, mean(m), yerr=np.nan_to_num(err(m)), marker="o", capsize=3, lw=1)
            ax.set_title(m + (" (objective)" if m == obj else ""), fontsize=8)
            ax.set_xlabel(keys[0], fontsize=8)
            if labels:
                ax.set_xticks(range(len(labels)), labels, fontsize=6, rotation=20)
            ax.tick_params(labelsize=7)
    elif len(keys) == 2:
        xs, ys = axes[keys[0]], axes[keys[1]]
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in table:
            i = [str(v) for v in xs].index(str(r[keys[0]]))
            j = [str(v) for v in ys].index(str(r[keys[1]]))
            grid[j, i] = r[f"{obj}_mean"]
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in xs], fontsize=7)
        ax.set_yticks(range(len(ys)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in ys], fontsize=7)
        ax.set_xlabel(keys[0], fontsize=8)
        ax.set_ylabel(keys[1], fontsize=8)
        for j in range(len(ys)):
            for i in range(len(xs)):
                if np.isfinite(grid[j, i]):
                    ax.text(i, j, f"{grid[j, i]:.3g}", ha="center", va="center", fontsize=6, color="w")
        fig.colorbar(im, ax=ax, label=obj)
    else:
        fig, axs = plt.subplots(1, len(keys), figsize=(3.0 * len(keys), 3.0), sharey=True)
        for ax, k in zip(axs, keys):
            x, labels = _axis_coords([r[k] for r in table], axes[k])
            ax.plot(x, mean(obj), "o", ms=3, alpha=0.7)
            ax.set_xlabel(k, fontsize=8)
            if labels:
                ax.set_xticks(range(len(labels)), labels, fontsize=6, rotation=20)
            ax.tick_params(labelsize=7)
        axs[0].set_ylabel(obj, fontsize=8)
    fig.suptitle(f"sweep: {obj} ({objective['goal']}), mean and 95 % interval over rollouts", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def tuning_figure(curves: dict, evaluation: list[dict], path: str) -> None:
    """Left: each method's validated incumbent against the simulated training env-steps ({method:
    [(env_steps, objective)]}).  Right: each candidate's held-out paired difference to the base config with
    its 95 % interval (rows of tune.evaluate)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.0))
    for m, c in curves.items():
        a.plot([e for e, _ in c], [o for _, o in c], marker=".", lw=1, label=m)
    a.set_xlabel("simulated training env-steps", fontsize=8)
    a.set_title("validation objective of the incumbent", fontsize=8)
    a.legend(fontsize=6)
    mean = np.array([r["diff_mean"] for r in evaluation], float)
    ci = np.array([r["diff_ci95"] for r in evaluation], float)
    b.bar(range(len(evaluation)), mean, yerr=np.abs(ci.T - mean), color="#4477aa", capsize=3)
    b.axhline(0.0, color="k", lw=0.5)
    b.set_xticks(range(len(evaluation)), [r["candidate"] for r in evaluation], rotation=20, ha="right", fontsize=6)
    b.set_title("held-out objective − base (paired 95 % interval)", fontsize=8)
    for ax in (a, b):
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def contest_figure(result: dict, path: str) -> None:
    """The contest's learning curves (contest.answer's result): each method-seed's incumbent on the curve set
    against its training env-steps, the start point at 0, one colour per method, and T (the target, measured on
    the target set) dashed."""
    fig, a = plt.subplots(figsize=(6, 3.4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (m, seeds) in enumerate(result["curves"].items()):
        for k, c in enumerate(seeds):
            a.plot([0] + [r["env_steps"] for r in c], [result["start_curve"]] + [r["objective"] for r in c],
                   marker=".", lw=1, color=colours[i % len(colours)], alpha=0.8, label=m if k == 0 else None)
    a.axhline(result["target_T"], color="k", ls="--", lw=0.7, label="T (target set)")
    a.axvline(result["budget"] * result["gradient_share"], color="0.6", lw=0.5)
    a.set_xlabel("training env-steps per seed", fontsize=8)
    a.set_ylabel("objective on the curve set", fontsize=8)
    a.set_title(f"{result['problem']}: every seed of every method", fontsize=8)
    a.legend(fontsize=6)
    a.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def diagnosis_figure(table: list[dict], tangents: dict, keys: list[str], path: str) -> None:
    """Left: cos(pathwise, FD) per interaction type and objective term (``diagnose.summary``); right: the TCP
    tangent's norm ‖∂p_t/∂θ‖ over the horizon per interaction (the largest over the parameters), log scale."""
    names = list(dict.fromkeys(r["interaction"] for r in table))
    terms = list(dict.fromkeys(r["term"] for r in table))
    grid = np.full((len(terms), len(names)), np.nan)
    for r in table:
        grid[terms.index(r["term"]), names.index(r["interaction"])] = r["cos_pathwise_fd"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    im = a.imshow(grid, vmin=-1, vmax=1, cmap="RdBu", aspect="auto")
    a.set_xticks(range(len(names)), names, fontsize=7, rotation=30)
    a.set_yticks(range(len(terms)), terms, fontsize=7)
    for j in range(len(terms)):
        for i in range(len(names)):
            if np.isfinite(grid[j, i]):
                a.text(i, j, f"{grid[j, i]:.2f}", ha="center", va="center", fontsize=6)
    fig.colorbar(im, ax=a, label="cos(pathwise, FD)")
    for name in names:
        b.semilogy(np.max(tangents[name], axis=0) + 1e-12, lw=1, label=name)
    b.set_xlabel("window", fontsize=8)
    b.set_ylabel(f"max over {len(keys)} parameters of ‖∂p_t/∂θ‖", fontsize=8)
    b.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pareto(points: np.ndarray) -> np.ndarray:
    """(n,) bool: the points (n, 2) that no other point is at least as good as in both coordinates and better in
    one (both minimized)."""
    p = np.asarray(points, float)
    better_eq = (p[None, :, :] <= p[:, None, :]).all(axis=2) & (p[None, :, :] < p[:, None, :]).any(axis=2)
    return ~better_eq.any(axis=1)


def front_figure(fronts: dict, path: str) -> None:
    """The held-out candidates of several tunings (``fronts``: {tuning: its evaluation rows}) as a trade-off:
    RMS scan-force error [N] against guiding effort [N] (from the terms: 2 N √force_err, 10 N guiding_effort),
    null-space leakage as colour (5 mm null_leakage), a candidate with more hard-limit events than its base
    config crossed out, and the front of the others drawn through."""
    pts, marks = [], ("o", "s", "^", "D", "v", "P")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for j, (name, rows) in enumerate(fronts.items()):
        base = rows[0]
        for r in rows:
            x, y = 2.0 * np.sqrt(r["term_force_err"]), 10.0 * r["term_guiding_effort"]
            worse = any(r[k] > base[k] for k in ("ev_force", "ev_stop", "ev_joint", "ev_nonfinite"))
            sc = ax.scatter(x, y, c=[5.0 * r["term_null_leakage"]], cmap="viridis", vmin=0, vmax=5,
                            marker=marks[j % len(marks)], edgecolors="r" if worse else "k", s=40)
            if worse:
                ax.plot(x, y, "rx", ms=10)
            else:
                pts.append((x, y))
            ax.annotate(f"{name}: {r['candidate']}", (x, y), fontsize=5, xytext=(3, 3), textcoords="offset points")
    if pts:
        p = np.array(pts)
        front = p[pareto(p)]
        front = front[np.argsort(front[:, 0])]
        ax.plot(front[:, 0], front[:, 1], "k--", lw=0.8, label="front (no more hard-limit events than the base)")
        ax.legend(fontsize=7)
    fig.colorbar(sc, ax=ax, label="null-space leakage [mm]")
    ax.set_xlabel("RMS scan-force error, held out [N]", fontsize=8)
    ax.set_ylabel("guiding effort, held out [N]", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
