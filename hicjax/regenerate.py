"""Generated regions of the Markdown documents: the tables of cited measurements, written from the raw files
under docs/runs/ instead of typed, so that a number cannot drift from its data.

A region is marked in the Markdown by an opening comment naming its generator and its arguments and a closing
one::

    <!-- generated: contest docs/runs/2026-12-21-h100/tune_gpu-evaluation.json -->
    | … the table … |
    <!-- end generated -->

``hicjax report --update FILE …`` rewrites every region of the files from its generator (``GENERATORS``);
``--check`` only says which regions differ from what their files give (tests/test_regenerate.py runs it on
README.md and docs/results.md).  The text around the regions stays written by hand.
"""

from __future__ import annotations

import json
import math
import os
import re

from hicjax.core.helpers import atomic_write
from hicjax.findings import render as findings
from hicjax.study.rowtables import _display, _interval, _num, acceptance, paired_metrics, paired_runs, study, variants
from hicjax.tuning.objective import FORCE_TOL
from hicjax.tuning.tune import correct_for_methods

# a body never spans another region's opening: a missing end marker is an error (``update``), not a merge
REGION = re.compile(r"(<!-- generated: (?P<spec>[^>]*?) -->\n)(?P<body>(?:(?!<!-- generated:).)*?)"
                    r"(<!-- end generated -->)", re.S)
OPENING = "<!-- generated:"


def contest(path: str) -> str:
    """The held-out table of a tuning contest (a tuning directory's evaluation.json): each method's objective,
    its paired difference to the base config uncorrected and corrected for the methods compared (bold where the
    interval excludes zero), the hard-limit events, the RMS scan-force error (FORCE_TOL √term), the null-space
    leakage term, the tuned values and the training env-steps."""
    with open(path) as fh:
        ev = json.load(fh)
    rows = ev["rows"] if "p_holm" in ev["rows"][0] else correct_for_methods(ev["rows"])
    params = [k for k in rows[0] if k.startswith(("controller.", "factors.", "thresholds.", "modes."))]
    units = ev.get("units", {})
    head = ["candidate", "held-out objective (95 % CI)", "− base, paired (95 % CI)",
            f"− base, corrected for {len(rows) - 1} methods (Holm p)", "force-limit / stop / joint-limit events",
            "RMS scan-force error [N]", "null-space leakage term",
            *(f"{k} [{units[k]}]" if units.get(k) else k for k in params), "training env-steps"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, r in enumerate(rows):
        ci = r["objective_ci95"]
        bold = lambda text, on: f"**{text}**" if on else text
        diff = "—" if i == 0 else bold(_interval(r["diff_mean"], *r["diff_ci95"]), r["excludes_zero"])
        holm = f" ({r['p_holm']:.2g})" if r.get("p_holm") is not None else ""
        corr = "—" if i == 0 else bold(_interval(r["diff_mean"], *r["diff_ci_corrected"]) + holm,
                                       r["excludes_zero_corrected"])
        cells = [r["candidate"], f"{_num(r['objective_mean'], 4)} [{_num(ci[0])}, {_num(ci[1])}]", diff, corr,
                 f"{r['ev_force']} / {r['ev_stop']} / {r['ev_joint']}",
                 _num(FORCE_TOL * math.sqrt(r["term_force_err"])), _num(r["term_null_leakage"], 2),
                 *(_num(r[k], 4) for k in params),
                 "—" if i == 0 else f"{r['train_env_steps'] / 1e6:.1f} M"]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def contest_budget(path: str) -> str:
    """The budget side of a tuning contest (evaluation.json): per method its training env-steps, wall time,
    the env-steps it needed for half of the best validation gain, its best validation objective within the
    contest's budget and its validation curve (env-steps in millions: objective) at every checkpoint."""
    with open(path) as fh:
        ev = json.load(fh)
    budget = ev["budget_env_steps"]
    out = [f"| method | training env-steps | wall [s] | env-steps to half the best gain | best validation within "
           f"{budget / 1e6:.1f} M | validation curve (M env-steps: objective) |", "|---|---|---|---|---|---|"]
    for m, curve in ev["curves"].items():
        within = [v for steps, v in curve if steps <= budget]
        points = ", ".join(f"{steps / 1e6:.1f}: {_num(v, 4)}" for steps, v in curve)
        half, wall = ev["half_gain"].get(m), ev["wall_s"].get(m)  # None: never reached half the gain
        out.append(f"| {m} | {ev['train_env_steps'][m] / 1e6:.1f} M | {'—' if wall is None else f'{wall:.0f}'} | "
                   f"{'never' if half is None else f'{half / 1e6:.1f} M'} | {_num(min(within), 4) if within else '—'} "
                   f"| {points} |")
    return "\n".join(out) + "\n"


# a line of ``hicjax bench``'s log (tables.bench_line): kind [physics], strategy, batch, rate, ratio, compile, memory
BENCH_LINE = re.compile(r"^\s*(?P<kind>\S+(?: \[warp\])?)\s+(?P<strategy>loop|vmap) batch\s+(?P<batch>\d+):\s+"
                        r"(?P<rate>[\d,]+) env-steps/s\s+ratio to bare\s+(?P<ratio>\S+)\s+compile\s+(?P<compile>[\d.]+) s"
                        r"\s+(?P<mem>\S+) MiB\s*$")


def bench_rows(path: str) -> list[dict]:
    """The rows of one ``hicjax bench`` run: its --json file, or the rows its log printed (older runs kept only
    the log)."""
    if path.endswith(".json"):
        with open(path) as fh:
            return json.load(fh)
    rows = []
    with open(path) as fh:
        for line in fh:
            m = BENCH_LINE.match(line)
            if m:
                kind, warp = m["kind"].removesuffix(" [warp]"), m["kind"].endswith("[warp]")
                rows.append({"kind": kind, "physics": "warp" if warp else "jax", "strategy": m["strategy"],
                             "batch": int(m["batch"]), "env_steps_per_s": float(m["rate"].replace(",", "")),
                             "ratio_to_bare": None if m["ratio"] == "—" else float(m["ratio"]),
                             "compile_s": float(m["compile"]),
                             "memory_bytes": None if m["mem"] == "—" else float(m["mem"]) * 2**20})
    if not rows:
        raise ValueError(f"{path}: no line of hicjax bench's rows in it")
    return rows


def bench(*paths: str) -> str:
    """The rows of ``hicjax bench`` runs (``bench_rows`` of each file, in order) as one table."""
    from hicjax.study.tables import bench_table

    return bench_table([r for p in paths for r in bench_rows(p)]) + "\n"


CHUNK_LINE = re.compile(r"^chunk (?P<i>\d+): (?P<n>\d+) rollouts simulated with their metrics (?P<s>[\d.]+) s after "
                        r"their start \((?P<rate>[\d,]+) env-steps/s\)")
DEVICE_LINE = re.compile(r"^chunk (?P<i>\d+): (?P<n>\d+) rollouts, device (?P<s>[\d.]+) s \((?P<rate>[\d,]+) env-steps/s;"
                         r".*host (?P<host>[\d.]+) s")


def sweep_rates(*paths: str) -> str:
    """The throughput of ``hicjax sweep`` runs, chunk by chunk, from their logs (sweep.log): rollouts, seconds and
    env-steps/s.  Logs since 2026-12-24 give each chunk's device seconds (dispatch to ready) and host seconds
    apart; older ones the seconds from the chunk's start to its metrics on the host (the compile inside the
    first chunk's), shown with the host column blank."""
    out = ["| sweep log | chunk | rollouts | device or start-to-metrics s | env-steps/s | host s |",
           "|---|---|---|---|---|---|"]
    for path in paths:
        with open(path) as fh:
            found = [m for line in fh for m in (DEVICE_LINE.match(line) or CHUNK_LINE.match(line),) if m]
        if not found:
            raise ValueError(f"{path}: no chunk line of hicjax sweep's log in it")
        out += [f"| {os.path.basename(path)} | {m['i']} | {int(m['n']):,} | {m['s']} | {m['rate']} | "
                f"{m.groupdict().get('host') or ''} |" for m in found]
    return "\n".join(out) + "\n"


# columns that are not metrics, (scale, unit) shown: scripts/rerun_rollouts.py --trace's and scenario descriptors'
COLUMN_UNITS = {"t": (1e3, "ms"), "neck_force": (1.0, "N"), "f_contact": (1.0, "N"), "push_mag": (1.0, "N"),
                "turn_mag": (1e3, "mm")}


def rows(path: str, *columns: str) -> str:
    """The rows of a small table (a rerun's rows or cycles, a diagnosis; .xz or not): its ``columns``, metrics in
    their display units (lengths in mm), booleans as yes/no, numbers to 3 digits.  A column given as ``COLUMN=VALUE``
    keeps only the rows whose COLUMN reads VALUE, or one of VALUE,VALUE… (``rollout=794``), and is not shown."""
    from hicjax.core.helpers import read_csv
    from hicjax.study.metrics import METRICS

    where = dict(c.split("=", 1) for c in columns if "=" in c)
    columns = tuple(c for c in columns if "=" not in c)
    if not columns:
        raise ValueError("rows FILE [COLUMN=VALUE…] COLUMN…: name the columns")
    table = [r for r in read_csv(path, tuple(dict.fromkeys([*where, *columns])))
             if all(str(r[k]) in v.split(",") for k, v in where.items())]
    if not table:
        raise ValueError(f"{path}: no row has {where}")
    shown = {c: _display(c) if c in METRICS else COLUMN_UNITS.get(c, (1.0, "")) for c in columns}
    shown = {c: (1.0, "") if u == "% of rollouts" else (k, u) for c, (k, u) in shown.items()}  # a row: yes/no

    def cell(v, scale: float, column: str) -> str:
        if column == "variant":
            return f"`{v}`"
        if v is None or v == "":
            return "—"
        if isinstance(v, bool):
            return "yes" if v else "no"
        if column == "rollout" or not isinstance(v, (int, float)):
            return str(v)
        return _num(scale * float(v) + 0.0)  # + 0.0: no "−0"
    head = [f"{c} [{u}]" if u else c for c, (_, u) in shown.items()]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(cell(r[c], shown[c][0], c) for c in columns) + " |" for r in table]
    return "\n".join(out) + "\n"


def gates(*paths: str) -> str:
    """The contest's gates (hicjax contest's gate.json, one per problem): the start's objective, the best draw's
    paired gain with its 95 % half-width, the gain in half-widths against the gate's ratio, and the best draw's
    gain again on fresh scenarios (its pick was on the gate's own)."""
    out = ["| problem | draws × scenarios | start objective | best draw's gain ± 95 % half-width | half-widths | gate "
           "| the best draw on fresh scenarios |", "|---|---|---|---|---|---|---|"]
    for path in paths:
        with open(path) as fh:
            g = json.load(fh)
        b, c = g["best"], g["confirm"]
        fresh = "—" if c.get("half_width") is None else f"{_num(c['gain'], 3)} ± {_num(c['half_width'], 2)}"
        out.append(f"| {g['problem']} | {g['draws']} × {g['rollouts']} | {_num(g['start_objective'], 4)} | "
                   f"{_num(b['gain'], 3)} ± {_num(b['half_width'], 2)} | {_num(b['half_widths'], 3)} | "
                   f"{'passes' if g['passed'] else 'fails'} (≥ {g['ratio']:g}) | {fresh} |")
    return "\n".join(out) + "\n"


GENERATORS = {"gates": gates, "contest": contest, "contest_budget": contest_budget, "acceptance": acceptance, "variants": variants, "study": study,
              "paired": paired_metrics, "paired_runs": paired_runs, "bench": bench, "sweep_rates": sweep_rates, "rows": rows,
              "findings": findings}
ROOTED = {"findings"}  # generators whose file names the tables they read, relative to the repository
PATH_ARGS = {"gates": None, "contest": 1, "contest_budget": 1, "acceptance": 1, "variants": 1, "study": 1, "paired": 1, "paired_runs": 2, "bench": None,
             "sweep_rates": None, "rows": 1, "findings": 1}  # how many leading arguments are files (None: all)


def _generate(spec: str, root: str) -> str:
    name, *args = spec.split()
    if name not in GENERATORS:
        raise ValueError(f"generated region '{spec}': unknown generator {name!r}, one of {list(GENERATORS)}")
    n_paths = len(args) if PATH_ARGS[name] is None else PATH_ARGS[name]
    args = [os.path.join(root, a) if i < n_paths else a for i, a in enumerate(args)]
    for a in args[:n_paths]:
        if not os.path.exists(a):
            raise FileNotFoundError(f"generated region '{spec}': {a!r} does not exist")
    return GENERATORS[name](*args, root=root) if name in ROOTED else GENERATORS[name](*args)


def update(paths: list[str], check: bool = False, root: str = ".") -> list[str]:
    """Rewrites every generated region of the Markdown files ``paths`` (file arguments relative to ``root``,
    the repository); with ``check`` writes nothing.  Returns the regions that were (or would be) changed, as
    'FILE: SPEC'."""
    changed = []
    for path in paths:
        with open(path) as fh:
            text = fh.read()

        def repl(m):
            body = _generate(m["spec"], root)
            if body != m["body"]:
                changed.append(f"{path}: {m['spec']}")
            return m.group(1) + body + m.group(4)

        new = REGION.sub(repl, text)
        if len(REGION.findall(text)) != text.count(OPENING):
            raise ValueError(f"{path}: a generated region's opening '{OPENING} …' has no '<!-- end generated -->' "
                             f"before the next region (or is malformed); close it")
        if new != text and not check:
            atomic_write(path, new)
    return changed
