"""Prose with cited numbers: the findings of README.md written as templates (docs/findings.yaml) whose numbers are
computed from the raw tables under docs/runs/ each time the region is generated (``hicjax.regenerate``).

A template is a bullet's text with placeholders ``{{OP FILE ARG…}}`` (FILE relative to the repository's root); the
rendered bullet ends with the files its placeholders read.
The ops, over a per-rollout table (a sweep's rollouts.csv, .xz or not) filtered by conditions ``COLUMN=VALUE``
(text; True/False for booleans) or ``COLUMN>VALUE`` (a number):

- ``count FILE COND…``: how many rows meet every condition, e.g. ``{{count F variant=axial neck_over_controller>0}}``;
- ``percent FILE COND… / COND…``: the first set's rows as a share of the second's, in % (2 digits, whole from 10 %);
- ``wilson FILE COND… / COND…``: the same with its Wilson 95 % interval;
- ``max FILE COLUMN SCALE COND…``: the largest value of COLUMN × SCALE among the rows (3 digits);
- ``sum FILE COLUMN COND…``: the sum of COLUMN over the rows (blank cells left out);
- ``paired FILE BASE VARIANT METRIC``: the paired difference VARIANT − BASE of METRIC in its display unit (paired-t
  95 % interval; the rows as ``rowtables.paired_metrics`` takes them);
- ``holm FILE CANDIDATE…``: a tuning evaluation.json's difference of CANDIDATE to the base, its interval corrected
  for the methods compared and Holm's p.
"""

from __future__ import annotations

import json
import math
import os
import re

from hicjax.core.helpers import read_csv
from hicjax.study.rowtables import _display, _group, _interval, _num, _ran, _value, _wilson
from hicjax.study.statistics import paired

OPS = ("count", "percent", "wilson", "max", "sum", "paired", "holm")
PLACEHOLDER = re.compile(r"\{\{(.+?)\}\}")
CONDITION = re.compile(r"^(?P<col>\w+)(?P<op>[=>])(?P<value>.+)$")


def _conditions(args) -> list[tuple]:
    out = []
    for a in args:
        m = CONDITION.match(a)
        if m is None:
            raise ValueError(f"condition {a!r}: expected COLUMN=VALUE or COLUMN>VALUE")
        out.append((m["col"], m["op"], m["value"]))
    return out


def _meets(row: dict, conds: list[tuple]) -> bool:
    for col, op, value in conds:
        x = row[col]
        if op == "=" and str(x) != value:
            return False
        if op == ">" and not _value(x) > float(value):
            return False
    return True


def _columns(op: str, args: list) -> list[str]:
    """The columns a placeholder reads (none for a JSON op)."""
    if op == "paired":
        return ["variant", "rollout", "failed", args[2]]
    if op == "holm":
        return []
    first = {"max": 2, "sum": 1}.get(op, 0)  # the arguments before the conditions
    conds = [a for a in args[first:] if a != "/"]
    return [*args[:min(first, 1)], *(c for c, _, _ in _conditions(conds))]


def _rows(table: list[dict], conds: list[tuple]) -> list[dict]:
    return [r for r in table if _meets(r, conds)]


def _finite(table: list[dict], col: str, conds: list[str]) -> list[float]:
    """COLUMN's values in the rows that meet the conditions, blank cells left out."""
    return [x for x in (_value(r[col]) for r in _rows(table, _conditions(conds))) if math.isfinite(x)]


def _split(args) -> tuple[list, list]:
    if "/" not in args:
        raise ValueError("percent and wilson need 'COND… / COND…' (the rows counted, then the rows they are of)")
    i = args.index("/")
    return _conditions(args[:i]), _conditions(args[i + 1:])


def _percent(x: float) -> str:
    """A share in %: whole numbers from 10 %, else 2 significant digits (0.0098)."""
    return f"{x:.0f}" if x >= 10 else _num(x, 2)


def value(spec: str, root: str = ".", tables: dict | None = None) -> str:
    """The text of one placeholder ``OP FILE ARG…`` (FILE relative to ``root``); ``tables``: {path: rows} already
    read with every column the placeholders of a document need (``render``), else the file is read here."""
    op, path, *args = spec.split()
    if op not in OPS:
        raise ValueError(f"{{{{{spec}}}}}: unknown op {op!r} ({', '.join(OPS)})")
    path = os.path.join(root, path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{{{{{spec}}}}}: {path!r} does not exist")
    table = (tables or {}).get(path)
    if table is None and op != "holm":
        table = read_csv(path, tuple(dict.fromkeys(_columns(op, args))) or None)
    if op == "count":
        return f"{len(_rows(table, _conditions(args))):,}"
    if op in ("percent", "wilson"):
        top, of = _split(args)
        n = len(_rows(table, of))
        k = len(_rows(table, top + of))
        if n == 0:
            raise ValueError(f"{{{{{spec}}}}}: no row meets {of}")
        if op == "percent":
            return f"{_percent(100.0 * k / n)} %"
        lo, hi = _wilson(k, n)
        return f"{_percent(100.0 * k / n)} % [{_percent(100.0 * lo)}, {_percent(100.0 * hi)}]"
    if op == "max":
        col, scale, *conds = args
        xs = _finite(table, col, conds)
        if not xs:
            raise ValueError(f"{{{{{spec}}}}}: no row has a value of {col}")
        return _num(float(scale) * max(xs))
    if op == "sum":
        col, *conds = args
        xs = _finite(table, col, conds)
        return _num(sum(xs), 4)
    if op == "paired":
        base, variant, metric = args
        scale = _display(metric)[0]
        by, order = _group(table)
        if base not in by or variant not in by:
            raise ValueError(f"{{{{{spec}}}}}: the file's variants are {order}")
        common = sorted(set(by[base]) & set(by[variant]))
        d = paired(scale * _ran(by[base], common, metric), scale * _ran(by[variant], common, metric))
        if "mean" not in d:
            raise ValueError(f"{{{{{spec}}}}}: {d['n']} pairs with a value, too few for an interval")
        return _interval(d["mean"], *d["ci95"])
    if op == "holm":
        from hicjax.tuning.tune import correct_for_methods

        with open(path) as fh:
            rows = json.load(fh)["rows"]
        rows = rows if "p_holm" in rows[0] else correct_for_methods(rows)
        (r,) = [r for r in rows if r["candidate"] == " ".join(args)]
        return f"{_interval(r['diff_mean'], *r['diff_ci_corrected'])} (p {r['p_holm']:.2g})"


def render(path: str, root: str = ".") -> str:
    """The Markdown bullets of a findings file (YAML: a list of bullets' template texts), every placeholder
    computed, each bullet wrapped at 116 columns and ending with the files it read."""
    import textwrap

    import yaml

    with open(path) as fh:
        items = yaml.safe_load(fh)
    if not isinstance(items, list) or not all(isinstance(t, str) for t in items):
        raise ValueError(f"{path}: expected a YAML list of bullet texts")
    specs = [m.group(1).split() for item in items for m in PLACEHOLDER.finditer(item)]
    needed = {}  # each table read once, with every column its placeholders need
    for op, path, *args in specs:
        needed.setdefault(os.path.join(root, path), []).extend(_columns(op, args))
    tables = {p: read_csv(p, tuple(dict.fromkeys(cols))) for p, cols in needed.items() if cols and os.path.exists(p)}
    out = []
    for item in items:
        text = " ".join(item.split())
        files = list(dict.fromkeys(m.group(1).split()[1] for m in PLACEHOLDER.finditer(text)))
        text = PLACEHOLDER.sub(lambda m: value(m.group(1), root, tables), text)
        text += f" ({', '.join(files)})" if files else ""
        out.append(textwrap.fill(text, 116, initial_indent="- ", subsequent_indent="  ", break_on_hyphens=False))
    return "\n".join(out) + "\n"
