"""Where a contest gate's spread comes from: the start point against the gate's best draw (and, given, any other
parameter values) on N of the gate's scenarios, per objective term (weighted), paired.  Writes OUT/terms.json
(per-scenario terms of every point) and prints the Markdown table of docs/results.md ("The contest's gates").
  python scripts/gate_terms.py SPEC GATE_JSON N OUT [NAME=KEY:VALUE,KEY:VALUE ...] [--set KEY=VALUE ...]
(--set: overrides of the spec's base config, e.g. controller.stiffness_filter=0.03 for a gate run before 2026-12-25)
e.g. python scripts/gate_terms.py sweeps/tune_mistuned.yaml \\
       docs/runs/2026-12-24-h100-gates/contest/tune_mistuned/gate.json 64 docs/runs/2026-12-24-cpu/gate-terms \\
       defaults=controller.K1g[2]:1,controller.K2g:50,factors.f_0:12,factors.p_scale[2]:1"""
import json
import os
import sys

import numpy as np

from hicjax.core import config
from hicjax.tuning import contest, engines


def main(spec: str, gate_json: str, n: str, out: str, *rest: str) -> None:
    named, sets = (rest[:rest.index("--set")], rest[rest.index("--set") + 1:]) if "--set" in rest else (rest, ())
    c = contest.Contest(spec, config.parse_overrides(list(sets)))
    tu = c.tu
    gate = json.load(open(gate_json))
    points = {"start": {k: float(v) for k, v in tu.z0().items()},
              "the best draw": {p.key: float(p.z_of(gate["best"][p.key])) for p in tu.params}}
    for item in named:
        name, values = item.split("=", 1)
        vals = dict(kv.rsplit(":", 1) for kv in values.split(","))
        points[name] = {p.key: float(p.z_of(float(vals[p.key]))) for p in tu.params}
    b = tu.plan().batch(int(n), c.gate["seed"])
    res = engines.batch_values_many(tu, list(points.values()), b, "loop")
    terms = {name: {"objective": np.asarray(v).tolist(), **{k: np.asarray(x).tolist() for k, x in aux.items()}}
             for name, (v, aux) in zip(points, res)}
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "terms.json"), "w") as fh:
        json.dump({"spec": spec, "overrides": list(sets), "gate": gate_json, "n": int(n), "seed": c.gate["seed"],
                   "weights": tu.weights,
                   "points": {k: tu.values(z) for k, z in points.items()}, "terms": terms}, fh, default=float)
    w = {k: x for k, x in tu.weights.items() if x}
    shown = ["over_force", "force_err", "incomplete", "null_leakage"]
    print("| start − | objective: gain (sd) | " + " | ".join(shown) + " | the rest (largest mean) |")
    print("|---" * (len(shown) + 3) + "|")
    start = terms["start"]
    for name in list(points)[1:]:
        d = {k: (np.asarray(start[k]) - np.asarray(terms[name][k])) * w[k] for k in w}
        d_obj = np.asarray(start["objective"]) - np.asarray(terms[name]["objective"])
        rest = max(abs(d[k].mean()) for k in w if k not in shown)
        cells = [f"{d[k].mean():.3g} ({d[k].std(ddof=1):.3g})" for k in shown]
        print(f"| {name} | {d_obj.mean():.3g} ({d_obj.std(ddof=1):.3g}) | " + " | ".join(cells) + f" | ≤ {rest:.2g} |")


if __name__ == "__main__":
    main(*sys.argv[1:])
