"""Chosen rollouts of a seed rerun under named variants, paired (rollout r is the same scenario in every variant):
for asking, of the rollouts a GPU table picked out (a crossing, a stop), what a change does to them.

    python scripts/rerun_rollouts.py --seed 20261226 --rollouts 8734,794,305 --out runs/rerun.csv \
        --variant default --variant fast_fall controller.stiffness_filter=0.005

``--rollouts`` takes indices, or ``FILE[@VARIANT]:COLUMN>VALUE``: the rollouts of a per-rollout table (a sweep's
rollouts.csv, .xz or not; only VARIANT's rows) whose COLUMN exceeds VALUE; ``--limit N`` keeps the first N in
index order.  Every variant is the default config with its own KEY=VALUE overrides (the 12 s default mix unless
one changes it).  Writes one row per variant and rollout: the metrics of docs/metrics.md and the scenario's
descriptors.  Prints progress.  ``--trace FILE`` also writes, per variant and rollout, the control cycles around
the neck's largest force (``--window`` cycles either side; every cycle recorded, ``run.stride=1``, which leaves
the metrics as they are): the time, the probe–neck force, the F/T reading along the probe axis and the mode; and
each rollout's row then counts its cycles in contact (neck force > 5 N) and its one-cycle contact drop-outs
(< 1 N between two cycles in contact), which no metric of docs/metrics.md counts.

A rerun on another machine is not the GPU's rollout bit for bit (float rounding differs): a crossing within a
fraction of a newton of the limit may not repeat, which is why the variants are compared with each other here,
never with the table the rollouts were picked from.
"""

from __future__ import annotations

import argparse
import re
import sys
import time

import jax
import numpy as np

from hicjax.core import config as config_mod
from hicjax.core.helpers import read_csv, write_csv
from hicjax.cycle.batch import broadcast_params, run_items
from hicjax.control.modes import MODE_NAMES
from hicjax.cycle.plan import make_plan
from hicjax.sim.scenario import DESCRIPTORS, Batch, describe
from hicjax.study.metrics import METRIC_NAMES, batch_metrics

PICK = re.compile(r"^(?P<file>.+?)(?:@(?P<variant>[^@:]+))?:(?P<column>\w+)>(?P<value>\S+)$")


def indices(arg: str) -> list[int]:
    """The rollout indices of ``--rollouts``: a comma list, or FILE[@VARIANT]:COLUMN>VALUE."""
    m = PICK.match(arg)
    if m is None:
        try:
            return sorted({int(x) for x in arg.split(",") if x})
        except ValueError:
            sys.exit(f"--rollouts: expected indices (3,17,20) or FILE[@VARIANT]:COLUMN>VALUE, got {arg!r}")
    try:
        value = float(m["value"])
    except ValueError:
        sys.exit(f"--rollouts: {m['value']!r} is not a number")
    keys = ("rollout", m["column"]) + (("variant",) if m["variant"] else ())
    try:
        rows = read_csv(m["file"], keys)
    except (FileNotFoundError, KeyError) as e:
        sys.exit(f"--rollouts: {e}")
    try:
        return sorted({int(r["rollout"]) for r in rows
                       if (not m["variant"] or r["variant"] == m["variant"]) and r[m["column"]] != ""
                       and float(r[m["column"]]) > value})
    except (TypeError, ValueError):
        sys.exit(f"--rollouts: column {m['column']!r} of {m['file']} is not numeric")


def chosen(pl, seed: int, idx: list[int]) -> Batch:
    """Rollouts idx of ``seed`` as one batch (each drawn as rollout i of the seed, as the sweep draws it)."""
    parts = [pl.batch(1, seed=seed, first=i) for i in idx]
    return jax.tree_util.tree_map(lambda *x: np.concatenate([np.asarray(a) for a in x]), *parts)


TRACE_FIELDS = ["variant", "rollout", "cycle", "t", "neck_force", "f_contact", "mode"]


def trace_rows(name: str, i: int, traj, j: int, window: int) -> list[dict]:
    """The cycles of rollout j of a per-cycle ``traj`` (stride 1) within ``window`` of its largest neck force:
    t [s], the probe–neck force [N], the F/T reading's true ᴱf_z [N], the mode."""
    f = np.asarray(traj.neck_f_peak[j])
    k = int(np.argmax(f))
    return [{"variant": name, "rollout": i, "cycle": c, "t": float(traj.t[j, c]), "neck_force": float(f[c]),
             "f_contact": float(traj.f_contact[j, c]), "mode": MODE_NAMES[int(traj.mode[j, c])]}
            for c in range(max(k - window, 0), min(k + window + 1, f.shape[0]))]


def dropouts(f: np.ndarray) -> dict:
    """One rollout's per-cycle probe–neck force f (T,) [N]: its cycles in contact (> 5 N) and its one-cycle
    drop-outs (< 1 N between two cycles in contact)."""
    f = np.asarray(f)
    return {"contact_cycles": int((f > 5.0).sum()),
            "contact_dropouts": int(((f[1:-1] < 1.0) & (f[:-2] > 5.0) & (f[2:] > 5.0)).sum())}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--rollouts", required=True)
    ap.add_argument("--variant", nargs="+", action="append", required=True, metavar=("NAME", "KEY=VALUE"))
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--out", required=True)
    ap.add_argument("--trace", default=None, help="also write the cycles around each rollout's neck-force peak here")
    ap.add_argument("--window", type=int, default=5, help="--trace: cycles either side of the peak")
    a = ap.parse_args(argv)
    if a.limit is not None and a.limit < 1:
        sys.exit(f"--limit must be at least 1, got {a.limit}")
    idx = indices(a.rollouts)[:a.limit]
    if not idx:
        sys.exit("--rollouts picked no rollout")
    rows, traces = [], []
    for name, *items in a.variant:
        try:
            cfg = config_mod.load(None, config_mod.parse_overrides(items + (["run.stride=1"] if a.trace else [])))
        except config_mod.ConfigError as e:
            sys.exit(f"variant {name}: {e}")
        pl = make_plan(cfg)
        b = chosen(pl, a.seed, idx)
        t0 = time.time()
        done = lambda k, n: print(f"\r{name}: {k}/{n} rollouts, {time.time() - t0:.0f} s", end="", file=sys.stderr,
                                  flush=True)
        traj = run_items(pl.rollout, broadcast_params(pl.params, len(idx)), b, progress=done)
        print(file=sys.stderr)
        for j, (i, m) in enumerate(zip(idx, batch_metrics(traj, cfg, float(pl.scene.mj.opt.timestep)))):
            sc, var = jax.tree_util.tree_map(lambda x: x[j], (b.scenarios, b.variations))
            rows.append({"variant": name, "rollout": i, "seed": a.seed, **m, **describe(sc, var)})
            if a.trace:
                traces += trace_rows(name, i, traj, j, a.window)
                rows[-1].update(dropouts(traj.neck_f_peak[j]))
    extra = ["contact_cycles", "contact_dropouts"] if a.trace else []
    write_csv(a.out, rows, ["variant", "rollout", "seed", *METRIC_NAMES, "failure", *DESCRIPTORS, *extra])
    print(f"wrote {len(rows)} rows to {a.out}")
    if a.trace:
        write_csv(a.trace, traces, TRACE_FIELDS)
        print(f"wrote {len(traces)} cycles to {a.trace}")


if __name__ == "__main__":
    main()
