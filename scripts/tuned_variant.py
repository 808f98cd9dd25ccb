"""The tuned candidate of a finished ``hicjax tune`` directory, as config overrides.

The candidate is picked on the validation batch, never on the held-out one: of every method's best validated
candidate (each already no worse than the base config in every hard-limit count there), the one with the lowest
validation objective.  Its held-out row (evaluation.json) is printed beside it, with the held-out part of the
shipping rule (selection.held_out_refusals: better than the base config with the interval corrected for the
methods compared, at most 0.05 N of RMS scan-force error lost); ``--config`` writes the candidate as a config
file only when that part holds (the 12 s safety acceptance and the widened model are GPU sweeps of their own,
scripts/gpu_safety_study.sh).

    python scripts/tuned_variant.py sweeps/tune.yaml runs/gpu/tune
    python scripts/tuned_variant.py sweeps/tune.yaml runs/gpu/tune --study sweeps/study.yaml --out study.yaml
        # the study spec with its ``tuned`` variant set to the candidate (for a GPU run before it is shipped)
    python scripts/tuned_variant.py sweeps/tune.yaml runs/gpu/tune --config configs/tuned-NAME.yaml
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import yaml

from hicjax.tuning import objective, search, selection, tune, tunespec


def pick(tune_dir: str) -> tuple[str, dict]:
    """(method, its best validation record) with the lowest validation objective among the methods that ship a
    candidate of their own (``selection.shipped``: one that beat the base config on validation), the gradient,
    every search and CMA-ES with the gradient injected alike."""
    bests = {}
    with open(os.path.join(tune_dir, "result.json")) as fh:
        bests["gradient"] = json.load(fh)["best"]
    for m in (*search.METHODS, search.HYBRID):
        path = os.path.join(tune_dir, f"search-{m}.json")
        if os.path.exists(path):
            with open(path) as fh:
                bests[m] = json.load(fh).get("result", {}).get("best")
    bests = {m: b for m, b in bests.items() if b is not None and selection.shipped(b)}
    if not bests:
        sys.exit(f"{tune_dir}: no method has a validated candidate that beats the base config without crossing a "
                 f"hard limit more often; nothing to ship")
    method = min(bests, key=lambda m: bests[m]["objective"])
    return method, bests[method]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("spec", help="the tuning spec the directory was made with")
    ap.add_argument("tune_dir")
    ap.add_argument("--study", help="a sweep spec whose `tuned` variant is to be replaced")
    ap.add_argument("--out", help="where the changed sweep spec goes (with --study)")
    ap.add_argument("--config", help="write the candidate here as a config file, if the held-out rule lets it ship")
    a = ap.parse_args(argv)
    tu = tunespec.load(a.spec)
    method, best = pick(a.tune_dir)
    over = tu.overrides_at(best["z"])
    print(f"{method}: validation objective {best['objective']:.5g} (events {best['by_event']})")
    ev_path = os.path.join(a.tune_dir, "evaluation.json")
    refusals = ["the directory has no held-out evaluation (evaluation.json)"]
    if os.path.exists(ev_path):
        with open(ev_path) as fh:
            rows = json.load(fh)["rows"]
        rows = rows if "p_holm" in rows[0] else tune.correct_for_methods(rows)
        by_name = {r["candidate"]: r for r in rows}
        name = next((n for n in by_name
                     if n == f"{method} search" or (method == "gradient" and n.startswith("gradient"))), None)
        if name:
            r, lo, hi = by_name[name], *by_name[name]["diff_ci_corrected"]
            holm = "—" if r.get("p_holm") is None else f"{r['p_holm']:.3g}"
            print(f"held-out: objective {r['objective_mean']:.5g}, paired difference {r['diff_mean']:+.4g} "
                  f"[{r['diff_ci95'][0]:+.4g}, {r['diff_ci95'][1]:+.4g}], corrected for {len(rows) - 1} methods "
                  f"[{lo:+.4g}, {hi:+.4g}] (Holm p {holm}), events "
                  + ", ".join(f"{k} {r[k]} (base {rows[0][k]})" for k in objective.EVENTS))
            refusals = selection.held_out_refusals(rows, name)
        else:
            refusals = [f"evaluation.json has no row of the picked method {method!r}"]
    print("held-out rule: " + ("may ship (then the 12 s acceptance and the widened model)" if not refusals
                               else "nothing ships: " + "; ".join(refusals)))
    if a.config:
        if refusals:
            return 1
        tune.write_config(tu, best["z"], a.config, f"tuned by hicjax tune ({a.tune_dir}), {method}: picked on "
                          f"validation (objective {best['objective']:.5g}); held-out rule passed")
        print(f"wrote {a.config}")
    print(yaml.safe_dump(over, sort_keys=False, default_flow_style=None), end="")
    if a.study:
        with open(a.study) as fh:
            spec = yaml.safe_load(fh)
        spec["variants"]["tuned"] = over
        with open(a.out, "w") as fh:
            yaml.safe_dump(spec, fh, sort_keys=False)
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
