"""``hicjax report DIR… [--out docs]``: the README's tables and figures, regenerated from result directories.

Each DIR is recognized by what it holds:
  * a sweep of named variants (``hicjax sweep sweeps/study.yaml``): points.csv and spec.yaml with
    ``variants`` → the per-variant table of the study's metrics (mean and 95 % interval) and a bar chart;
  * a tuning directory (``hicjax tune``): evaluation.json → the held-out table;
  * a run directory (``hicjax run``): its metric table (summary.json) and its figures (rollout0.png, histograms.png);
  * a bench JSON file (``hicjax bench --json``) → its table.
Writes ``OUT/report.md`` (all sections, each naming its source) and the figures beside it.
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import yaml

from hicjax.core.helpers import read_csv
from hicjax.study import plots, tables
from hicjax.tuning.tune import correct_for_methods

STUDY_METRICS = (  # (metric, label, scale, unit)
    ("force_peak", "peak ᴱf_z (F/T)", 1.0, "N"),
    ("neck_force_peak", "peak probe–neck force", 1.0, "N"),
    ("scan_force_rms_err", "RMS ᴱf_z error scanning", 1.0, "N"),
    ("time_over_force_limit", "time over 20 N", 1.0, "s"),
    ("transition_tau_jump", "τ step at a mode change", 1.0, "N m"),
    ("tau_rate_peak", "peak abs τ̇ sent", 1e-3, "kN m/s"),
    ("null_leakage", "null-space leakage (events only)", 1e3, "mm"),
    ("avoid_clearance", "clearance while avoiding", 1e3, "mm"),
    ("null_force_change", "ᴱf_z change in null-space events", 1.0, "N"),
    ("contact_force", "doctor–link force while contacting", 1.0, "N"),
    ("link_force_peak", "doctor–link peak force", 1.0, "N"),
    ("guiding_effort", "guiding effort", 1.0, "N"),
    ("passivity", "passivity measure, controller port", 1.0, "J"),
    ("passive", "passivity within its tolerance", 100.0, "% of rollouts"),
    ("passivity_loop", "passivity measure, closed loop", 1.0, "J"),
    ("tank_min", "lowest tank energy", 1.0, "J"),
    ("raw_rate_peak", "peak raw τ̇ of the law", 1e-3, "kN m/s"),
    ("would_stop", "would stop the real robot", 100.0, "% of rollouts"),
    ("iso_neck_margin", "ISO/TS 15066 margin, neck", 1.0, "N"),
    ("iso_hand_margin", "ISO/TS 15066 margin, hand", 1.0, "N"),
    ("scan_complete", "scan completed", 100.0, "% of rollouts"),
    ("time_to_complete", "time to complete the scan", 1.0, "s"),
)


# metrics that exist only where their event happened: shown with the number of rollouts that had it
EVENT_METRICS = ("null_leakage", "null_force_change", "avoid_clearance", "contact_force", "contact_yield",
                 "guiding_effort", "time_to_complete")


def study_table(points: list[dict], rollouts: int, metrics_=STUDY_METRICS) -> str:
    """Per variant and metric: mean ± half the 95 % interval; event metrics add (rollouts with the event)."""
    head = "| variant | " + " | ".join(f"{lab} [{u}]" for _, lab, _, u in metrics_) + " | failed |"
    out = [head, "|---" * (len(metrics_) + 2) + "|"]
    for p in points:
        cells = []
        for m, _, scale, _ in metrics_:
            mean, lo, hi = (float(p[f"{m}_{s}"]) * scale for s in ("mean", "lo", "hi"))
            cell = ("—" if not np.isfinite(mean) else
                    f"{mean:.3g} ± {(hi - lo) / 2:.2g}" if np.isfinite(hi) else f"{mean:.3g}")
            if m in EVENT_METRICS and f"{m}_n" in p:
                cell += f" ({int(p[f'{m}_n'])})"
            cells.append(cell)
        out.append(f"| {p['variant']} | " + " | ".join(cells) + f" | {int(p['failed'])}/{rollouts} |")
    return "\n".join(out)


def paired_table(pairs: list[dict], metrics_=STUDY_METRICS) -> str:
    """Per variant and metric: the paired difference to the first variant, mean [95 % interval] and d_z; bold
    where the interval excludes zero, "≈" (no detectable difference) where it does not."""
    variants = list(dict.fromkeys(r["variant"] for r in pairs))
    by = {(r["variant"], r["metric"]): r for r in pairs}
    head = "| variant − default | " + " | ".join(f"{lab} [{u}]" for _, lab, _, u in metrics_) + " |"
    out = [head, "|---" * (len(metrics_) + 1) + "|"]
    for v in variants:
        cells = []
        for m, _, scale, _ in metrics_:
            r = by.get((v, m))
            if r is None or not np.isfinite(float(r["diff_mean"])):
                cells.append("—")
                continue
            d, lo, hi = (float(r[k]) * scale for k in ("diff_mean", "diff_lo", "diff_hi"))
            text = f"{d:+.3g} [{lo:+.2g}, {hi:+.2g}] d={float(r['d_z']):.2g} n={int(r['pairs'])}"
            cells.append(f"**{text}**" if str(r["excludes_zero"]) == "True" else f"≈ {text}")
        out.append(f"| {v} | " + " | ".join(cells) + " |")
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


def crossings_table(rows: list[dict], limit: float) -> str:
    """Per variant: the rollouts whose F/T reading crossed the force limit, those whose probe–neck contact force
    did, and of the latter the rollouts with over-limit time attributed to each cause (metrics.FORCE_CAUSES; a
    rollout can count under several), from a sweep's rollouts.csv rows."""
    from hicjax.study.metrics import FORCE_CAUSES

    by = {}
    for r in rows:
        by.setdefault(r.get("variant", r.get("point")), []).append(r)
    pos = lambda rs, k: sum(1 for r in rs if float(r[k] or 0.0) > 0.0)
    head = (f"| variant | rollouts | F/T reading > {limit:g} N | neck contact > {limit:g} N | "
            + " | ".join(f"of which {c}" for c in FORCE_CAUSES) + " | reading only (a push on the probe) |")
    out = [head, "|---" * (5 + len(FORCE_CAUSES)) + "|"]
    for v, rs in by.items():
        out.append(f"| {v} | {len(rs)} | {pos(rs, 'time_over_force_limit')} | {pos(rs, 'time_neck_over_limit')} | "
                   + " | ".join(str(pos(rs, f"neck_over_{c}")) for c in FORCE_CAUSES)
                   + f" | {pos(rs, 'time_reading_only_over')} |")
    return "\n".join(out)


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
    text = (f"### Study: {name} (`{d}`)\n\n{where}; mean ± half the 95 % interval over the rollouts that did not "
            f"fail (event metrics: over the rollouts with the event, their number in brackets).\n\n"
            f"{study_table(points, spec['rollouts'])}\n\n![{name}]({fig})\n")
    if os.path.isfile(os.path.join(d, "rollouts.csv")):
        limit = spec["base_config"]["scenario"]["force_limit"]
        text += (f"\nRollouts crossing the {limit:g} N force limit, in the F/T reading and in the probe–neck contact, "
                 f"the latter by cause (rollout.neck_force_causes):\n\n"
                 f"{crossings_table(read_csv(os.path.join(d, 'rollouts.csv')), limit)}\n")
    if os.path.isfile(os.path.join(d, "paired.csv")):
        text += (f"\nPaired differences to `{points[0]['variant']}` on the same scenarios (mean [95 % interval], "
                 f"paired t; d = d_z effect size; n = pairs; bold: the interval excludes zero):\n\n"
                 f"{paired_table(read_csv(os.path.join(d, 'paired.csv')))}\n")
    return text


def _section_tune(d: str, out: str, name: str) -> str:
    with open(os.path.join(d, "evaluation.json")) as fh:
        ev = json.load(fh)
    if "p_holm" not in ev["rows"][0]:  # written before the correction: computed from its per-scenario values
        ev["rows"] = correct_for_methods(ev["rows"])
    fig = f"{name}.png"
    plots.tuning_figure({m: [tuple(x) for x in c] for m, c in ev["curves"].items()}, ev["rows"], os.path.join(out, fig))
    half = "".join(f"| {m} | {ev['wall_s'].get(m, float('nan')):.1f} | {h if h is not None else 'never'} |\n"
                   for m, h in ev["half_gain"].items())
    return (f"### Tuning (`{d}`: {ev['eval_rollouts']} held-out scenarios, {ev['budget_env_steps']:,} training "
            f"env-steps per method)\n\n{tables.evaluation_table(ev['rows'], ev.get('units'))}\n\n"
            f"| method | wall [s] | env-steps to half the best gain |\n|---|---|---|\n{half}\n![{name}]({fig})\n")


def _section_run(d: str, out: str, name: str) -> str:
    """A run directory: its metric table (mean, 95 % interval, the rollouts with a value, failures; from
    summary.json) beside its figures."""
    figs = []
    for src in ("rollout0.png", "histograms.png"):
        if os.path.isfile(os.path.join(d, src)):
            figs.append(f"{name}-{src}")
            shutil.copyfile(os.path.join(d, src), os.path.join(out, figs[-1]))
    table = ""
    if os.path.isfile(os.path.join(d, "summary.json")):
        with open(os.path.join(d, "summary.json")) as fh:
            table = tables.run_metric_table(json.load(fh)) + "\n\n"
    return f"### Run `{d}`\n\n{table}" + "".join(f"![{name}]({f})\n" for f in figs)


def _section_bench(path: str) -> str:
    try:
        with open(path) as fh:
            rows = json.load(fh)
        if not isinstance(rows, list) or not all(isinstance(r, dict) and "batch" in r for r in rows):
            raise ValueError("it holds no list of bench rows")
    except ValueError as e:  # json.JSONDecodeError is one
        raise ValueError(f"{path}: not a bench JSON file as `hicjax bench --json` writes ({e})") from None
    dev = rows[0].get("device", "?") if rows else "?"
    return f"### Bench (`{path}`, {dev}, {rows[0].get('steps', '?')} steps)\n\n{tables.bench_table(rows)}\n"


def _section_front(tunings: list[str], out: str) -> str:
    """The held-out candidates of several tuning directories (weightings of one problem) as one trade-off."""
    fronts = {}
    for d in tunings:
        with open(os.path.join(d, "evaluation.json")) as fh:
            fronts[os.path.basename(os.path.normpath(d))] = json.load(fh)["rows"]
    plots.front_figure(fronts, os.path.join(out, "front.png"))
    return (f"### The trade-off front ({', '.join(f'`{d}`' for d in tunings)})\n\nEvery method's held-out candidate "
            "of each tuning: RMS scan-force error against guiding effort, leakage as colour; a candidate with more "
            "hard-limit events than its base config is crossed out.\n\n![front](front.png)\n")


def _problem_of(d: str) -> str:
    """A tuning directory's problem: its spec.yaml without the training and validation seeds (what replicates
    of one contest share)."""
    with open(os.path.join(d, "spec.yaml")) as fh:
        spec = yaml.safe_load(fh)
    spec.pop("digest", None)
    spec.pop("seed", None)
    spec.get("validation", {}).pop("seed", None)
    return json.dumps(spec, sort_keys=True)


def replicates_table(evaluations: dict) -> str:
    """Replicates of one contest ({name: evaluation.json's dict}, the same held-out scenarios): each method's
    difference to the base config per replicate (corrected for the methods compared, bold where it excludes
    zero), and every pair of methods whose held-out order agrees in all replicates; a rank is claimed nowhere
    else."""
    rows = {k: {r["candidate"].removesuffix(" (= base config)"): r for r in
                (ev["rows"] if "p_holm" in ev["rows"][0] else correct_for_methods(ev["rows"]))}
            for k, ev in evaluations.items()}
    names = list(evaluations)
    methods = [m for m in rows[names[0]] if m != "base config" and all(m in rows[k] for k in names)]
    cell = lambda r: (lambda t: f"**{t}**" if r.get("excludes_zero_corrected") else t)(
        f"{r['diff_mean']:+.3g} [{r['diff_ci_corrected'][0]:+.3g}, {r['diff_ci_corrected'][1]:+.3g}]")
    lines = ["| method | " + " | ".join(names) + " |", "|---" * (1 + len(names)) + "|"]
    lines += [f"| {m} | " + " | ".join(cell(rows[k][m]) for k in names) + " |" for m in methods]
    agree = [f"{a} < {b}" for a in methods for b in methods if a != b
             and all(rows[k][a]["objective_mean"] < rows[k][b]["objective_mean"] for k in names)]
    return ("\n".join(lines) + f"\n\nHeld-out order the same in all {len(names)} replicates: "
            + (", ".join(agree) if agree else "none") + ".\n")


def _section_replicates(group: list[str]) -> str:
    evs = {}
    for d in group:
        with open(os.path.join(d, "evaluation.json")) as fh:
            evs[os.path.basename(os.path.normpath(d))] = json.load(fh)
    return (f"### Replicates of one contest ({', '.join(f'`{d}`' for d in group)})\n\nEach method's held-out "
            f"difference to the base config, corrected for the methods compared (Bonferroni, 95 % family-wise):\n\n"
            f"{replicates_table(evs)}")


def report(dirs: list[str], out: str = "docs") -> str:
    """Writes OUT/report.md and its figures; returns the Markdown.  Several tuning directories also give the
    trade-off front of their held-out candidates."""
    os.makedirs(out, exist_ok=True)
    sections = []
    tunings = [d for d in dirs if os.path.isfile(os.path.join(d, "evaluation.json"))]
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
    groups: dict = {}
    for d in tunings:
        if os.path.isfile(os.path.join(d, "spec.yaml")):
            groups.setdefault(_problem_of(d), []).append(d)
    for group in groups.values():
        if len(group) > 1:
            sections.append(_section_replicates(group))
    if len(groups) > 1 or (len(tunings) > 1 and not groups):
        sections.append(_section_front(tunings, out))
    text = "\n".join(sections)
    with open(os.path.join(out, "report.md"), "w") as fh:
        fh.write(f"<!-- written by: hicjax report {' '.join(dirs)} --out {out} -->\n\n{text}")
    return text
