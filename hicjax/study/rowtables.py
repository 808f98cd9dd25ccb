"""Tables of a sweep's per-rollout rows (rollouts.csv, .xz or not) for the generated regions of the Markdown
documents (``hicjax.regenerate``): variants paired on the same scenarios, their events counted and compared by
McNemar's discordant pairs, their metrics by paired-t intervals.  Each function returns the region's Markdown."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as st

from hicjax.core.helpers import read_csv
from hicjax.study.statistics import paired, paired_events

def _num(x: float, digits: int = 3) -> str:
    """A number with ``digits`` significant digits, a minus sign, thousands separated."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    if abs(x) >= 1000:
        return f"{x:,.0f}".replace("-", "−")
    return f"{x:.{digits}g}".replace("-", "−")


def _signed(x: float, digits: int = 3) -> str:
    return ("+" if x >= 0 else "") + _num(x, digits)


def _interval(mean: float, lo: float, hi: float, digits: int = 3) -> str:
    return f"{_signed(mean, digits)} [{_signed(lo, digits)}, {_signed(hi, digits)}]"



def _wilson(k: int, n: int) -> tuple[float, float]:
    ci = st.binomtest(k, n).proportion_ci(0.95, method="wilson")
    return ci.low, ci.high


def acceptance(path: str, base: str, other: str) -> str:
    """The safety acceptance of ``other`` against ``base`` (two variants of a sweep's rollouts.csv, .xz or not,
    paired on the same scenarios): per variant the rollouts, failures, would-stop rollouts (Wilson 95 %), the
    controller's 20 N crossings (rollouts, the longest), passive and books closed, the largest passivity
    tolerance; paired differences of the RMS scan-force error, the neck's peak force and scan completion."""
    by, _ = _by_variant(path, ("failed", "would_stop", "neck_over_controller", "passive", "books_closed",
                               "passivity_tol", "scan_force_rms_err", "neck_force_peak", "scan_complete"))
    common = sorted(set(by[base]) & set(by[other]))
    col = lambda v, k: np.array([_value(by[v][i][k]) for i in common])
    n = len(common)
    lines = [f"| {n:,} rollouts per variant, paired | `{base}` | `{other}` |", "|---|---|---|"]

    def rate(v, k):
        c = int(np.nansum(col(v, k) > 0))
        lo, hi = _wilson(c, n)
        return f"{c} ({100 * c / n:.3g} % [{100 * lo:.2g}, {100 * hi:.2g}])"

    ctrl = lambda v: col(v, "neck_over_controller")
    per = {
        "failed": lambda v: str(int(np.nansum(col(v, "failed")))),
        "would stop a Panda (Wilson 95 %)": lambda v: rate(v, "would_stop"),
        "the controller's 20 N crossings (Wilson 95 %)": lambda v: rate(v, "neck_over_controller"),
        "most controller-attributed time over the limit in one rollout [ms]":
            lambda v: _num(1e3 * float(np.nanmax(ctrl(v)))),
        "passive and books closed": lambda v: f"{int(np.nansum(col(v, 'passive') * col(v, 'books_closed')))}",
        "largest passivity tolerance [mJ]": lambda v: _num(1e3 * float(np.nanmax(col(v, "passivity_tol")))),
    }
    lines += [f"| {name} | {f(base)} | {f(other)} |" for name, f in per.items()]
    for key, label, scale in (("scan_force_rms_err", "RMS scan-force error [N]", 1.0),
                              ("neck_force_peak", "neck's peak force [N]", 1.0),
                              ("scan_complete", "scan complete [%]", 100.0)):
        a, b = scale * col(base, key), scale * col(other, key)
        d = paired(a, b)
        lines.append(f"| {label}: mean; `{other}` − `{base}`, paired (95 % CI, n = {d['n']:,}) | "
                     f"{_num(float(np.nanmean(a)))} | {_num(float(np.nanmean(b)))}; "
                     f"{_interval(d['mean'], *d['ci95'])} |")
    return "\n".join(lines) + "\n"


def _by_variant(path: str, keys: tuple) -> tuple[dict, list]:
    """({variant: {rollout: row}}, the variants in the file's order) of a sweep's rollouts.csv (.xz or not),
    the rows holding ``keys`` only (the tables are large)."""
    return _group(read_csv(path, ("variant", "rollout", *keys)))


def _group(rows: list[dict]) -> tuple[dict, list]:
    """({variant: {rollout: row}}, the variants in the rows' order) of per-rollout rows."""
    order = list(dict.fromkeys(r["variant"] for r in rows))
    return {v: {r["rollout"]: r for r in rows if r["variant"] == v} for v in order}, order


def _value(x) -> float:
    """A parsed cell as a float: True/False 1/0, an empty or missing cell NaN."""
    return np.nan if x is None or x == "" else float(x)


def _ran(rows: dict, common: list, key: str) -> np.ndarray:
    """``key`` of one variant's rows ({rollout: row}) at the rollouts ``common`` as floats: the robot interface's
    events (metrics.EVENTS) and ``failed`` for every rollout, as they are kept when one fails; any other metric
    NaN where the rollout failed (its quality metrics are blank there, as in the sweep's points.csv)."""
    from hicjax.study.metrics import EVENTS

    x = np.array([_value(rows[i][key]) for i in common])
    if key == "failed" or key in EVENTS:
        return x
    return np.where(np.array([_value(rows[i]["failed"]) for i in common]) > 0, np.nan, x)


def _fixed(mean: float, lo: float, hi: float, decimals: int) -> str:
    """A paired difference and its interval with a fixed number of decimals (tiny ones read as ±0.000)."""
    f = lambda x: (f"{x:+,.{decimals}f}" if round(x, decimals) != 0 else f"{0:.{decimals}f}").replace("-", "−")
    return f"{f(mean)} [{f(lo)}, {f(hi)}]"


def variants(path: str, base: str, *names: str) -> str:
    """Each variant of a sweep's rollouts.csv (``names``, default all but ``base``) paired with ``base`` on the
    same scenarios: would-stop rollouts (of them, those with FRANKA_MISSES_STOP lost commands in a row, a stop no
    law can prevent), the controller's 20 N crossings (rollouts; of them with a head turn; the longest; the
    discordant pairs against ``base`` and McNemar's p), any crossing of the neck's limit, the F/T reading's
    crossings the neck does not feel (a push on the probe), passive and books
    closed, the least tank level, and the paired differences of scan completion, the RMS scan-force error and the
    neck's peak force."""
    from hicjax.sim.faults import FRANKA_MISSES_STOP

    by, order = _by_variant(path, ("would_stop", "command_lost_run", "neck_over_controller", "turn",
                                   "time_neck_over_limit", "time_reading_only_over", "passive", "books_closed",
                                   "tank_min", "scan_complete",
                                   "scan_force_rms_err", "neck_force_peak"))
    names = names or tuple(v for v in order if v != base)
    unknown = [v for v in (base, *names) if v not in by]
    if unknown:
        raise ValueError(f"{path} has no variant {unknown[0]!r} (it has {order})")
    common = sorted(set.intersection(*(set(by[v]) for v in (base, *names))))
    col = lambda v, k: np.array([_value(by[v][i][k]) for i in common])
    lines = [f"| variant ({len(common):,} rollouts each, paired) | would stop (of them ≥ {FRANKA_MISSES_STOP} lost "
             f"commands in a row) | the controller's 20 N crossings (with a head turn; longest [ms]) | crossings "
             f"only here / only in `{base}` (McNemar p) | any 20 N crossing | the F/T reading's alone | passive and "
             f"books closed | least tank "
             f"level [J] | scan complete − `{base}` [points] (95 % CI) | RMS scan-force error − `{base}` [N] "
             f"(95 % CI) | the neck's peak force − `{base}` [N] (95 % CI) |", "|---" * 11 + "|"]
    for v in (base, *names):
        stop, lost = col(v, "would_stop") > 0, col(v, "command_lost_run") >= FRANKA_MISSES_STOP
        ctrl = col(v, "neck_over_controller")
        turn = col(v, "turn") > 0
        if v == base:
            dc = de = dp = mc = "—"
        else:
            c, e, pk = (paired(scale * col(base, k), scale * col(v, k)) for k, scale in
                        (("scan_complete", 100.0), ("scan_force_rms_err", 1.0), ("neck_force_peak", 1.0)))
            dc, de, dp = (_fixed(d["mean"], *d["ci95"], k) if "mean" in d else "—"  # < 2 finite pairs
                          for d, k in ((c, 2), (e, 3), (pk, 2)))
            m = paired_events(col(base, "neck_over_controller"), ctrl)
            mc = f"{m['only_other']} / {m['only_base']} ({m['p']:.2g})"
        lines.append(f"| `{v}` | {int(stop.sum())} ({int((stop & lost).sum())}) | {int((ctrl > 0).sum())} "
                     f"({int(((ctrl > 0) & turn).sum())}; {_num(1e3 * float(np.nanmax(ctrl)))}) | {mc} | "
                     f"{int((col(v, 'time_neck_over_limit') > 0).sum())} | "
                     f"{int((col(v, 'time_reading_only_over') > 0).sum())} | "
                     f"{int(np.nansum(col(v, 'passive') * col(v, 'books_closed')))} | "
                     f"{_num(float(np.nanmin(col(v, 'tank_min'))))} | {dc} | {de} | {dp} |")
    return "\n".join(lines) + "\n"


# the study table's columns: (metric, label, scale, how): "rate" the % of rollouts with it > 0, "mean" its mean
# (event metrics: with their number), "sum" a count; events of the robot interface (metrics.EVENTS) over every
# rollout, the rest over those that did not fail
STUDY_COLUMNS = (
    ("would_stop", "would stop the real robot [% of rollouts]", 100.0, "rate"),
    ("raw_rate_peak", "peak raw τ̇ [kN m/s]", 1e-3, "mean"),
    ("transition_tau_jump", "τ step at a mode change [N m]", 1.0, "mean"),
    ("passive", "passive, books closed [% of rollouts]", 100.0, "rate"),
    ("tank_min", "each rollout's lowest tank, mean [J]", 1.0, "mean"),
    ("time_neck_over_limit", "neck > 20 N [% of rollouts]", 100.0, "rate"),
    ("neck_over_controller", "the controller's 20 N crossings [rollouts]", 1.0, "sum"),
    ("neck_force_peak", "peak probe–neck force [N]", 1.0, "mean"),
    ("scan_force_rms_err", "RMS ᴱf_z error [N]", 1.0, "mean"),
    ("null_leakage", "null-space leakage [mm] (rollouts)", 1e3, "event"),
    ("scan_complete", "scan completed [%]", 100.0, "mean"),
)
# the paired differences the study's text cites: (metric, label, scale, decimals); the 0/1 events (STUDY_EVENTS)
# as their discordant pairs with McNemar's exact p instead of a mean difference
STUDY_PAIRED = (
    ("would_stop", "would stop: only here / only in base (McNemar)", 1.0, 0),
    ("raw_rate_peak", "peak raw τ̇ [kN m/s]", 1e-3, 2),
    ("passive", "passive: only here / only in base (McNemar)", 1.0, 0),
    ("neck_force_peak", "peak neck force [N]", 1.0, 2),
    ("scan_force_rms_err", "RMS ᴱf_z error [N]", 1.0, 3),
    ("null_leakage", "null-space leakage [mm]", 1e3, 2),
    ("scan_complete", "scan completed: only here / only in base (McNemar)", 1.0, 0),
    ("failed", "failed: only here / only in base (McNemar)", 1.0, 0),
)
STUDY_EVENTS = ("would_stop", "passive", "scan_complete", "failed")


def _paired_cell(a: np.ndarray, b: np.ndarray, event: bool, scale: float, decimals: int, n: int) -> str:
    """One cell of the study's paired table, b against a on the same scenarios (NaN: no value there): 0/1 events
    as the discordant pairs (only b / only a) with McNemar's exact p, else the paired difference and its paired-t
    95 % interval; bold where p < 0.05 or the interval excludes zero; the pairs named when fewer than ``n``."""
    if event:
        ok = np.isfinite(a) & np.isfinite(b)
        m = paired_events(a[ok], b[ok])
        text = f"{m['only_other']} / {m['only_base']} (p {m['p']:.2g}" + (")" if ok.sum() == n else
                                                                        f", n = {int(ok.sum())})")
        return f"**{text}**" if m["p"] < 0.05 else text
    d = paired(scale * a, scale * b)
    if "mean" not in d:
        return "—"
    text = _fixed(d["mean"], *d["ci95"], decimals) + ("" if d["n"] == n else f" (n = {d['n']})")
    return f"**{text}**" if d["excludes_zero"] else text


def study(path: str, base: str) -> str:
    """The study's two tables from a sweep's rollouts.csv (.xz or not), every variant on the same scenarios: per
    variant the means of STUDY_COLUMNS (rates as % of rollouts; "passive" needs the books closed as well; the
    robot interface's events, metrics.EVENTS, over every rollout, as they are kept when one fails, the quality
    metrics over the rollouts that did not fail, as the sweep's points.csv) and the failures; then each variant
    against ``base`` on the same scenarios: the 0/1 events as discordant pairs with McNemar's exact p, the rest as
    the paired difference (paired-t 95 % interval over the scenarios where both have a value); bold where p < 0.05
    or the interval excludes zero."""
    keys = {k for k, *_ in STUDY_COLUMNS} | {k for k, *_ in STUDY_PAIRED} | {"books_closed"}
    by, order = _by_variant(path, tuple(sorted(keys)))
    if base not in by:
        raise ValueError(f"{path} has no variant {base!r} (it has {order})")
    common = sorted(set.intersection(*(set(by[v]) for v in order)))
    n = len(common)

    def col(v, k):  # "passive": within the tolerance and the books closed
        x = _ran(by[v], common, k)
        return x * _ran(by[v], common, "books_closed") if k == "passive" else x

    lines = [f"| variant ({n:,} rollouts each) | " + " | ".join(lab for _, lab, _, _ in STUDY_COLUMNS)
             + " | failed |", "|---" * (len(STUDY_COLUMNS) + 2) + "|"]
    for v in order:
        cells = []
        for k, _, scale, how in STUDY_COLUMNS:
            x = col(v, k)
            ok = x[np.isfinite(x)]
            if how == "rate":
                cells.append(_num(scale * float(np.mean(ok > 0))) if ok.size else "—")
            elif how == "sum":
                cells.append(str(int(np.sum(ok > 0))))
            elif how == "event":
                cells.append(f"{_num(scale * float(ok.mean())) if ok.size else '—'} ({ok.size})")
            else:
                cells.append(_num(scale * float(ok.mean())) if ok.size else "—")
        fails = int(np.nansum(col(v, "failed") > 0))
        lines.append(f"| `{v}` | " + " | ".join(cells) + f" | {fails}/{n} |")
    lines += ["", f"| `variant` − `{base}`, paired | " + " | ".join(lab for _, lab, _, _ in STUDY_PAIRED) + " |",
              "|---" * (len(STUDY_PAIRED) + 1) + "|"]
    for v in (v for v in order if v != base):
        cells = []
        for k, _, scale, dec in STUDY_PAIRED:
            cells.append(_paired_cell(col(base, k), col(v, k), k in STUDY_EVENTS, scale, dec, n))
        lines.append(f"| `{v}` | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _display(metric: str) -> tuple[float, str]:
    """The scale and unit a metric is shown in: lengths in mm, booleans in % of rollouts, else its own unit."""
    from hicjax.study.metrics import METRICS

    if metric not in METRICS:
        raise ValueError(f"no metric {metric!r}: one of docs/metrics.md")
    unit = METRICS[metric][0]
    return {"m": (1e3, "mm"), "bool": (100.0, "% of rollouts")}.get(unit, (1.0, unit))


def paired_metrics(path: str, base: str, *metrics: str) -> str:
    """For each variant of a sweep's rollouts.csv but ``base`` and each of ``metrics``: the variant's mean and the
    base's over the same scenarios, and the paired difference variant − base (paired-t 95 % interval, n pairs:
    event metrics count only the scenarios where both have the event; bold where the interval excludes zero); the
    robot interface's events (metrics.EVENTS) and ``failed`` over every rollout, the rest over those that did not
    fail.  ``base`` written BASE:V1,V2 pairs it with those variants only (a sweep of several populations, each
    with its own base)."""
    if not metrics:
        raise ValueError("paired FILE BASE METRIC…: name the metrics")
    shown = {m: _display(m) for m in metrics}
    by, order = _by_variant(path, ("failed", *metrics))
    base, _, only = base.partition(":")
    if only:
        missing = [v for v in only.split(",") if v not in by]
        if missing:
            raise ValueError(f"{path} has no variant {missing} (it has {order})")
        order = [v for v in order if v in only.split(",") or v == base]
    if base not in by:
        raise ValueError(f"{path} has no variant {base!r} (it has {order})")
    lines = [f"| variant − `{base}` (paired, 95 % CI) | " + " | ".join(f"{m} [{u}]: `{base}` → variant; difference (n)"
                                                               for m, (_, u) in shown.items()) + " |",
             "|---" * (len(metrics) + 1) + "|"]
    for v in (v for v in order if v != base):
        lines.append(f"| `{v}` | " + " | ".join(_paired_cells(by[base], by[v], shown)) + " |")
    return "\n".join(lines) + "\n"


def _paired_cells(before: dict, after: dict, shown: dict) -> list[str]:
    """One table row's cells: per metric of ``shown`` ({metric: (scale, unit)}) the means of ``before`` and
    ``after`` ({rollout: row}) over their common rollouts and the paired difference after − before."""
    common = sorted(set(before) & set(after))
    cells = []
    for m, (scale, _) in shown.items():
        a, b = scale * _ran(before, common, m), scale * _ran(after, common, m)
        ok = np.isfinite(a) & np.isfinite(b)
        d = paired(a, b)
        if "mean" not in d:
            cells.append(f"— ({d['n']})")
            continue
        text = f"{_num(float(a[ok].mean()))} → {_num(float(b[ok].mean()))}; {_interval(d['mean'], *d['ci95'])}"
        cells.append((f"**{text}**" if d["excludes_zero"] else text) + f" ({d['n']})")
    return cells


def paired_runs(before: str, after: str, *metrics: str) -> str:
    """Two sweeps of the same scenarios (rollout r of a variant is the same scenario in both: the same spec and
    seed, another code or model): for each variant in both files and each of ``metrics``, the mean in ``before``
    and in ``after`` and the paired difference after − before (as ``paired_metrics``)."""
    if not metrics:
        raise ValueError("paired_runs BEFORE AFTER METRIC…: name the metrics")
    shown = {m: _display(m) for m in metrics}
    (by_a, order), (by_b, _) = _by_variant(before, ("failed", *metrics)), _by_variant(after, ("failed", *metrics))
    both = [v for v in order if v in by_b]
    if not both:
        raise ValueError(f"{before} and {after} have no variant in common")
    lines = ["| variant (paired, 95 % CI) | " + " | ".join(f"{m} [{u}]: before → after; difference (n)"
                                                        for m, (_, u) in shown.items()) + " |",
             "|---" * (len(metrics) + 1) + "|"]
    lines += [f"| `{v}` | " + " | ".join(_paired_cells(by_a[v], by_b[v], shown)) + " |" for v in both]
    return "\n".join(lines) + "\n"
