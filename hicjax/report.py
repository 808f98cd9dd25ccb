"""``hicjax report DIR… [--out docs]``: the README's tables and figures, regenerated from result directories.

Each DIR is recognized by what it holds:
  * a sweep of named variants (``hicjax sweep sweeps/study.yaml``): points.csv and spec.yaml with
    ``variants`` → the per-variant table of the study's metrics (mean and 95 % interval) and a bar chart;
  * a tuning directory (``hicjax tune``): evaluation.json → the held-out table;
  * a run directory (``hicjax run``): rollout0.png → copied as the run's figure;
  * a bench JSON file (``hicjax bench --json``) → its table.
Writes ``OUT/results.md`` (all sections, each naming its source) and the figures beside it.
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import yaml

from hicjax import plots, tables
from hicjax.helpers import read_csv

STUDY_METRICS = (  # (metric, label, scale, unit)
    ("force_peak", "peak ᴱf_z", 1.0, "N"),
    ("scan_force_rms_err", "RMS ᴱf_z error scanning", 1.0, "N"),
    ("time_over_force_limit", "time over 20 N", 1.0, "s"),
    ("transition_tau_jump", "τ step at a mode change", 1.0, "N m"),
    ("tau_rate_peak", "peak abs τ̇ sent", 1e-3, "kN m/s"),
    ("null_leakage", "null-space leakage (events only)", 1e3, "mm"),
    ("avoid_clearance", "clearance while avoiding", 1e3, "mm"),
    ("contact_force", "doctor–link force while contacting", 1.0, "N"),
    ("link_force_peak", "doctor–link peak force", 1.0, "N"),
    ("guiding_effort", "guiding effort", 1.0, "N"),
    ("passivity", "passivity measure, controller port", 1.0, "J"),
    ("passive", "passivity ≤ 10 mJ", 100.0, "% of rollouts"),
    ("passivity_loop", "passivity measure, closed loop", 1.0, "J"),
    ("tank_min", "lowest tank energy", 1.0, "J"),
    ("raw_rate_peak", "peak raw τ̇ of the law", 1e-3, "kN m/s"),
    ("would_stop", "would stop the real robot", 100.0, "% of rollouts"),
    ("iso_neck_margin", "ISO/TS 15066 margin, neck", 1.0, "N"),
    ("iso_hand_margin", "ISO/TS 15066 margin, hand", 1.0, "N"),
    ("scan_complete", "scan completed", 100.0, "% of rollouts"),
    ("time_to_complete", "time to complete the scan", 1.0, "s"),
)


def study_table(points: list[dict], rollouts: int) -> str:
    head = "| variant | " + " | ".join(f"{lab} [{u}]" for _, lab, _, u in STUDY_METRICS) + " | failed |"
    out = [head, "|---" * (len(STUDY_METRICS) + 2) + "|"]
    for p in points:
        cells = []
        for m, _, scale, _ in STUDY_METRICS:
            mean, lo, hi = (float(p[f"{m}_{s}"]) * scale for s in ("mean", "lo", "hi"))
            cells.append("—" if not np.isfinite(mean) else
                         f"{mean:.3g} ± {(hi - lo) / 2:.2g}" if np.isfinite(hi) else f"{mean:.3g}")
        out.append(f"| {p['variant']} | " + " | ".join(cells) + f" | {int(p['failed'])}/{rollouts} |")
    return "\n".join(out)


def study_figure(points: list[dict], path: str,
                 names=("force_peak", "transition_tau_jump", "null_leakage", "scan_force_rms_err")) -> None:
    plt = plots.plt
    spec = {m: (lab, scale, u) for m, lab, scale, u in STUDY_METRICS}
    fig, axs = plt.subplots(1, len(names), figsize=(3.0 * len(names), 3.0))
    labels = [str(p["variant"]) for p in points]
    for ax, m in zip(axs, names):
        lab, scale, unit = spec[m]
        mean = np.array([p[f"{m}_mean"] for p in points], float) * scale
        err = np.abs(np.array([[p[f"{m}_lo"] for p in points], [p[f"{m}_hi"] for p in points]], float) * scale - mean)
        ax.bar(range(len(points)), mean, yerr=np.nan_to_num(err), color="#4477aa", capsize=2)
        ax.set_xticks(range(len(points)), labels, rotation=60, ha="right", fontsize=7)
        ax.set_title(f"{lab} [{unit}]", fontsize=8)
        ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plots.plt.close(fig)


def _section_study(d: str, out: str, name: str) -> str:
    with open(os.path.join(d, "spec.yaml")) as fh:
        spec = yaml.safe_load(fh)
    points = read_csv(os.path.join(d, "points.csv"))
    if "variants" not in spec:
        raise ValueError(f"{d!r} is a sweep over axes, not a study of named variants (see sweeps/study.yaml); "
                         "its own sweep.png and points.csv are its report")
    with open(os.path.join(d, "summary.json")) as fh:
        summary = json.load(fh)
    fig = f"{name}.png"
    study_figure(points, os.path.join(out, fig))
    where = f"{summary['items']} rollouts ({spec['rollouts']} per variant, seed {spec['seed']}, " \
            f"{spec['base_config']['scenario']['duration']:g} s each), {summary['devices']} device(s), " \
            f"strategy {summary['strategy']}"
    return (f"### Study: {name} (`{d}`)\n\n{where}; mean ± half the 95 % interval over the rollouts.\n\n"
            f"{study_table(points, spec['rollouts'])}\n\n![{name}]({fig})\n")


def _section_tune(d: str, out: str, name: str) -> str:
    with open(os.path.join(d, "evaluation.json")) as fh:
        ev = json.load(fh)
    rows, units = (ev["rows"], ev.get("units")) if isinstance(ev, dict) else (ev, None)
    with open(os.path.join(d, "result.json")) as fh:
        history = json.load(fh)["history"]
    fig = f"{name}.png"
    plots.tuning_figure(history, rows, os.path.join(out, fig))
    return f"### Tuning (`{d}`)\n\n{tables.evaluation_table(rows, units)}\n\n![{name}]({fig})\n"


def _section_run(d: str, out: str, name: str) -> str:
    fig = f"{name}.png"
    shutil.copyfile(os.path.join(d, "rollout0.png"), os.path.join(out, fig))
    return f"### Run `{d}`\n\n![{name}]({fig})\n"


def _section_bench(path: str) -> str:
    with open(path) as fh:
        rows = json.load(fh)
    dev = rows[0].get("device", "?") if rows else "?"
    return f"### Bench (`{path}`, {dev}, {rows[0].get('steps', '?')} steps)\n\n{tables.bench_table(rows)}\n"


def report(dirs: list[str], out: str = "docs") -> str:
    """Writes OUT/results.md and its figures; returns the Markdown."""
    os.makedirs(out, exist_ok=True)
    sections = []
    for d in dirs:
        name = os.path.basename(os.path.normpath(d)).replace(".json", "")
        if os.path.isfile(d) and d.endswith(".json"):
            sections.append(_section_bench(d))
        elif os.path.isfile(os.path.join(d, "points.csv")) and os.path.isfile(os.path.join(d, "spec.yaml")):
            sections.append(_section_study(d, out, name))
        elif os.path.isfile(os.path.join(d, "evaluation.json")):
            sections.append(_section_tune(d, out, name))
        elif os.path.isfile(os.path.join(d, "rollout0.png")):
            sections.append(_section_run(d, out, name))
        else:
            raise FileNotFoundError(f"{d!r} is neither a study sweep (points.csv), a tuning directory "
                                    "(evaluation.json), a run directory (rollout0.png) nor a bench JSON file")
    text = "\n".join(sections)
    with open(os.path.join(out, "results.md"), "w") as fh:
        fh.write(f"<!-- written by: hicjax report {' '.join(dirs)} --out {out} -->\n\n{text}")
    return text
