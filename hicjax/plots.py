"""Figures: the paper's per-rollout plots (experiments 1 and 2) and batch histograms.  Host-side only."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hicjax import modes  # noqa: E402

MODE_COLORS = ("#b7e4b0", "#f4a6a6", "#fbe29a", "#a9c8f5", "#f7c6e0", "#c9b3f0")  # waiting green, scanning red,
# recovery yellow, guiding blue (as in the paper's Fig. of experiment 1), avoiding pink, contacting purple


def _mode_bands(ax, t, mode):
    start = 0
    for i in range(1, len(mode) + 1):
        if i == len(mode) or mode[i] != mode[start]:
            ax.axvspan(t[start], t[min(i, len(t) - 1)], color=MODE_COLORS[mode[start]], alpha=0.5, lw=0)
            start = i


def rollout_figure(tr, path: str, kind: str = "experiment1", title: str = "") -> None:
    """One rollout (Trajectory fields of shape (T, ...)) as the paper's figure of experiment 1 or 2."""
    t, mode = np.asarray(tr.t), np.asarray(tr.mode)
    a = np.asarray(tr.a)
    err = np.linalg.norm(np.asarray(tr.x1_err)[:, :3], axis=1)
    if kind == "experiment1":
        rows = [("$a_h$", a[:, 0]), ("$a_p$", a[:, 1]), ("$a_f$", a[:, 2]), ("$k_{d1}$ [N/m]", np.asarray(tr.K1)[:, 0]),
                (r"$\|\tilde x_1\|$ [m]", err), ("$x_{1d}$ [m]", np.asarray(tr.p_d)), ("$^Ef_z$ [N]", np.asarray(tr.f_z))]
    else:
        rows = [(r"$\|\tilde x_1\|$ [m]", err), ("$^Ef_z$ [N]", np.asarray(tr.f_z)), ("$k_{d2}$ [N m/rad]", np.asarray(tr.K2)),
                ("$a_n$", a[:, 3]), ("$a_b$", a[:, 4])]
    fig, axes = plt.subplots(len(rows), 1, figsize=(7, 1.25 * len(rows) + 0.8), sharex=True)
    for ax, (label, y) in zip(axes, rows):
        _mode_bands(ax, t, mode)
        ax.plot(t, y, lw=1)
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("t [s]")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c, alpha=0.5) for c in MODE_COLORS]
    fig.legend(handles, modes.MODE_NAMES, loc="upper center", ncol=6, fontsize=7, frameon=False)
    if title:
        fig.suptitle(title, y=0.995, fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def histograms(rows: list[dict], path: str, names=("scan_force_mean", "force_peak", "scan_tracking_err",
                                                    "transitions", "null_disturbance", "tau_rate_peak",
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
