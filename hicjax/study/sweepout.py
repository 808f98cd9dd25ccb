"""A sweep's outputs from its finished chunks: rollouts.csv, points.csv (mean and 95 % interval per point),
paired.csv (every point against the first on the same scenarios), best.yaml, sweep.png and summary.json."""

from __future__ import annotations

import copy
import csv
import glob
import json
import os

import jax
import numpy as np
import yaml

from hicjax.core import config as config_mod
from hicjax.core.helpers import atomic_write, parse_cell, write_csv
from hicjax.sim import scenario
from hicjax.study import metrics
from hicjax.study.statistics import mean_interval, paired
from hicjax.study.sweepspec import Sweep, SweepError


def _row_key(r: dict) -> tuple[int, int]:
    return int(r["point"]), int(r["rollout"])


def read_chunks(out: str) -> dict:
    rows = {}
    for path in sorted(glob.glob(os.path.join(out, "chunks", "*.csv"))):
        with open(path, newline="") as fh:
            for r in csv.DictReader(fh):
                rows[_row_key(r)] = r
    return rows


def point_table(sw: Sweep, rows: list[dict]) -> list[dict]:
    """One row per point: its axis values, rollouts, failures and, per metric, the rollouts with a value, their
    mean and its 95 % interval."""
    out = []
    for i, pt in enumerate(sw.points):
        mine = [r for r in rows if r["point"] == i]
        ok = [r for r in mine if not r["failed"]]
        row = {"point": i, **pt, "rollouts": len(mine), "failed": len(mine) - len(ok)}
        for m in metrics.METRIC_NAMES:
            if m == "failed":
                continue
            s = mean_interval([r[m] for r in ok])
            row[f"{m}_n"] = s["n"]
            row[f"{m}_mean"] = s.get("mean", float("nan"))
            row[f"{m}_lo"], row[f"{m}_hi"] = s.get("ci95", [float("nan")] * 2)
        out.append(row)
    return out


def paired_table(sw: Sweep, rows: list[dict]) -> list[dict]:
    """Every point against point 0 (the first variant, by convention the default), per metric, on common random
    numbers: rollout r of each point saw the same scenario.  One row per (point, metric): pairs, the mean
    difference point − point 0, its paired 95 % interval, d_z and p (``statistics.paired``); failed rollouts'
    quality metrics are NaN, so their scenarios drop out of both sides, and ``failed`` is compared over all."""
    by_point = {}
    for r in rows:
        by_point.setdefault(r["point"], {})[r["rollout"]] = r
    base = by_point.get(0, {})
    out = []
    for i in range(1, len(sw.points)):
        mine = by_point.get(i, {})
        common = sorted(set(base) & set(mine))
        for m in metrics.METRIC_NAMES:
            x = [float(base[k][m]) for k in common]
            y = [float(mine[k][m]) for k in common]
            p = paired(x, y)
            out.append({"point": i, **sw.points[i], "metric": m, "pairs": p["n"], "diff_mean": p.get("mean", float("nan")),
                        "diff_lo": p.get("ci95", [float("nan")] * 2)[0], "diff_hi": p.get("ci95", [float("nan")] * 2)[1],
                        "d_z": p.get("d_z", float("nan")), "p": p.get("p", float("nan")),
                        "excludes_zero": p.get("excludes_zero", False)})
    return out


def ranked(sw: Sweep, table: list[dict]) -> list[dict]:
    """Points ordered by the objective's mean (best first); points with a failed rollout or no value last."""
    m, sign = sw.objective["metric"] + "_mean", (1.0 if sw.objective["goal"] == "min" else -1.0)
    return sorted(table, key=lambda r: (r["failed"] > 0, not np.isfinite(r[m]),
                                        sign * r[m] if np.isfinite(r[m]) else 0.0))


def finish(sw: Sweep, out: str, *, computed: int, wall: float, strategy: str, timing: dict | None = None) -> dict:
    from hicjax.study import plots

    raw = read_chunks(out)
    missing = sw.n_items - len(raw)
    if missing:
        raise SweepError(f"{missing} items of {out!r} are missing; rerun the same command to compute them")
    rows = []
    for (i, r), d in sorted(raw.items()):
        row = {k: parse_cell(v) for k, v in d.items()}
        row["failure"] = d["failure"]
        rows.append(row)
    fields = ["point", "rollout", "seed", *sw.axes, *metrics.METRIC_NAMES, "failure", *scenario.DESCRIPTORS]
    write_csv(os.path.join(out, "rollouts.csv"), rows, fields)
    table = point_table(sw, rows)
    write_csv(os.path.join(out, "points.csv"), table, list(table[0]))
    if len(sw.points) > 1:
        pairs = paired_table(sw, rows)
        write_csv(os.path.join(out, "paired.csv"), pairs, list(pairs[0]))
    best = ranked(sw, table)
    b = best[0]
    cfg = copy.deepcopy(sw.base_cfg)
    config_mod.apply_overrides(cfg, sw.overrides[b["point"]])
    atomic_write(os.path.join(out, "best.yaml"),
                 f"# best point of the sweep in {out} under {sw.objective}: point {b['point']} "
                 f"{sw.points[b['point']]}\n" + yaml.safe_dump(config_mod.to_dict(cfg), sort_keys=False))
    plots.sweep_figure(sw.axes, table, sw.objective, os.path.join(out, "sweep.png"))
    summary = {
        "points": len(sw.points), "rollouts_per_point": sw.rollouts, "items": sw.n_items,
        "computed_now": computed, "wall_time_s": wall, "strategy": strategy, "devices": len(jax.devices()),
        "s_per_item": wall / computed if computed else None, **(timing or {}), "objective": sw.objective,
        "best": [{k: r[k] for k in ("point", *sw.axes, sw.objective["metric"] + "_mean",
                                    sw.objective["metric"] + "_lo", sw.objective["metric"] + "_hi", "failed")}
                 for r in best[:5]],
    }
    atomic_write(os.path.join(out, "summary.json"), json.dumps(summary, indent=2))
    return summary
