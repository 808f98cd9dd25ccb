"""The tables the commands print and the report writes (plain text and Markdown), every number with its unit."""

from __future__ import annotations

from hicjax.study.metrics import METRICS, unit

SUMMARY = ("scan_force_mean", "scan_force_rms_err", "force_peak", "scan_tracking_err", "scan_progress", "transitions",
           "null_leakage", "link_force_peak", "tau_rate_peak", "passivity")


def summary_table(summary: dict, names=SUMMARY) -> str:
    """The run summary: mean, min and max of each metric over the rollouts that did not fail."""
    labels = {k: f"{k} [{METRICS[k][0]}]" for k in names}
    w = max(len(x) for x in labels.values())
    lines = [f"{'metric [unit]':{w}s} {'mean':>10s} {'min':>10s} {'max':>10s}   (n)"]
    for k in names:
        s = summary.get(k, {})
        if not s.get("n"):
            lines.append(f"{labels[k]:{w}s} {'-':>10s}")
            continue
        lines.append(f"{labels[k]:{w}s} {s['mean']:10.4g} {s['min']:10.4g} {s['max']:10.4g}   ({s['n']})")
    lines.append(f"rollouts: {summary['rollouts']}, failed: {summary['failed']}, wall time {summary['wall_time_s']:.1f} s")
    return "\n".join(lines)


def run_metric_table(summary: dict) -> str:
    """A run's summary.json as Markdown: every metric's mean, 95 % interval and the rollouts with a value (event
    metrics exist only where their event happened; the failed rollouts' quality metrics are left out), its unit."""
    lines = [f"{summary['rollouts']} rollouts, {summary['failed']} failed.", "",
             "| metric | unit | mean | 95 % interval | rollouts with a value |", "|---|---|---|---|---|"]
    for k, (u, _) in METRICS.items():
        st = summary.get(k)
        if not isinstance(st, dict) or not st.get("n"):
            continue
        lo, hi = st["ci95"]
        lines.append(f"| {k} | {u} | {st['mean']:.4g} | [{lo:.4g}, {hi:.4g}] | {st['n']} |")
    return "\n".join(lines)


def best_table(summary: dict) -> str:
    """The sweep's best points by its objective, with the objective's 95 % interval."""
    m = summary["objective"]["metric"]
    lines = [f"best points by {m} [{unit(m)}] ({summary['objective']['goal']}):"]
    for r in summary["best"]:
        vals = ", ".join(f"{k}={v}" for k, v in r.items() if k not in ("point", "failed") and not k.startswith(m))
        lines.append(f"  point {r['point']:4d}  {m} = {r[m + '_mean']:.4g} [{r[m + '_lo']:.4g}, {r[m + '_hi']:.4g}]"
                     f"  {vals}{'  (failures: ' + str(r['failed']) + ')' if r['failed'] else ''}")
    return "\n".join(lines)


def evaluation_table(rows: list[dict], units: dict | None = None) -> str:
    """The held-out comparison of hicjax tune: the objective, the paired difference to the first row (bold
    where its interval excludes zero), the hard-limit events, the terms and the parameters; ``units``:
    {column: unit}."""
    units = units or {}
    skip = ("candidate", "objective_mean", "objective_ci95", "diff_mean", "diff_ci95", "d_z", "p", "excludes_zero", "n",
            "values", "p_holm", "diff_ci_corrected", "excludes_zero_corrected")
    keys = [k for k in rows[0] if k not in skip]
    corrected = "diff_ci_corrected" in rows[0]
    head = ("| candidate | objective (95 % CI) | − base, paired (95 % CI) | "
            + ("− base, corrected for the methods compared (Holm p) | " if corrected else "") + "d_z | n | "
            + " | ".join(f"{k} [{units[k]}]" if units.get(k) else k for k in keys) + " |")
    lines = [head, "|" + "---|" * (5 + corrected + len(keys))]
    fmt = lambda x: f"{x:.4g}" if isinstance(x, float) else str(x)
    for r in rows:
        ci = r["objective_ci95"] or [float("nan")] * 2
        dc = r["diff_ci95"]
        diff = f"{r['diff_mean']:+.4g} [{dc[0]:+.4g}, {dc[1]:+.4g}]"
        cells = [f"**{diff}**" if r.get("excludes_zero") else diff]
        if corrected:
            cc = r["diff_ci_corrected"]
            text = (f"{r['diff_mean']:+.4g} [{cc[0]:+.4g}, {cc[1]:+.4g}] (p {r['p_holm']:.2g})"
                    if r.get("p_holm") is not None else "—")
            cells.append(f"**{text}**" if r.get("excludes_zero_corrected") else text)
        lines.append(f"| {r['candidate']} | {r['objective_mean']:.4g} [{ci[0]:.4g}, {ci[1]:.4g}] | "
                     + " | ".join(cells)
                     + f" | {fmt(r['d_z']) if r.get('d_z') is not None else '—'} | {r['n']} | "
                     + " | ".join(fmt(r[k]) for k in keys) + " |")
    return "\n".join(lines)


def _bench_kind(r: dict) -> str:
    return r["kind"] + (" [warp]" if r.get("physics") == "warp" else "")


def bench_line(r: dict) -> str:
    mem = f"{r['memory_bytes'] / 2**20:9.1f} MiB" if r.get("memory_bytes") else "        — MiB"
    ratio = f"{r['ratio_to_bare']:6.3f}" if r.get("ratio_to_bare") else "     —"
    return (f"{_bench_kind(r):>17} {r['strategy']:>5} batch {r['batch']:>6}: "
            f"{r['env_steps_per_s']:12,.0f} env-steps/s  "
            f"ratio to bare {ratio}  compile {r['compile_s']:6.1f} s  {mem}")


def bench_table(rows: list[dict]) -> str:
    """A Markdown table of ``hicjax bench`` rows."""
    out = ["| kind | strategy | batch | env-steps/s | ratio to bare | compile [s] | memory [MiB] |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        kind = _bench_kind(r)
        if "error" in r:
            out.append(f"| {kind} | {r['strategy']} | {r['batch']} | failed: {r['error'][:60]} | | | |")
            continue
        mem = f"{r['memory_bytes'] / 2**20:.1f}" if r.get("memory_bytes") else "—"
        ratio = f"{r['ratio_to_bare']:.3f}" if r.get("ratio_to_bare") else "—"
        out.append(f"| {kind} | {r['strategy']} | {r['batch']:,} | {r['env_steps_per_s']:,.0f} | {ratio} | "
                   f"{r['compile_s']:.1f} | {mem} |")
    return "\n".join(out)
