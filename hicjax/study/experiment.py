"""`hicjax run`: a batch of randomized closed-loop rollouts → a run directory.

The directory holds config.yaml (the resolved config), metrics.csv (one row per rollout; docs/metrics.md),
summary.json (statistics over the rollouts), trajectories.npz (the recorded windows, for render and view),
rollout0.png (the paper-style figure of the first rollout) and histograms.png.  A non-empty directory is
never written into unless ``force``.
"""

from __future__ import annotations

import json
import os
import time

import jax
import numpy as np
import yaml

from hicjax.core import config as config_mod
from hicjax.core.helpers import atomic_write, claim_dir, is_writer, write_csv
from hicjax.sim import scenario
from hicjax.cycle.batch import run_batch, take
from hicjax.cycle.plan import make_plan
from hicjax.cycle.rollout import Trajectory
from hicjax.study import metrics, plots

OUTPUTS = ("config.yaml", "metrics.csv", "summary.json", "trajectories.npz", "rollout0.png", "histograms.png")


def run(cfg: config_mod.Config, out: str, *, progress=None, figure: str = "experiment1", force: bool = False,
        note: str = "") -> tuple[list[dict], dict]:
    """Runs cfg.run.rollouts rollouts and writes the run directory ``out`` (refused when it is not empty, unless
    ``force``).  ``note``: a comment for config.yaml (how the config was made).  Returns (rows, summary).
    Under ``jax.distributed`` every process computes its share and gets all rows; process 0 writes."""
    writer = is_writer()
    if writer:
        claim_dir(out, force=force, outputs=OUTPUTS)
    atomic_write(os.path.join(out, "config.yaml"),
                 "".join(f"# {line}\n" for line in note.splitlines())
                 + yaml.safe_dump(config_mod.to_dict(cfg), sort_keys=False))
    plan = make_plan(cfg)
    t0 = time.perf_counter()
    traj = run_batch(plan.rollout, plan.params, plan.batch(), strategy=cfg.run.strategy, progress=progress)
    wall = time.perf_counter() - t0
    rows = metrics.batch_metrics(traj, cfg, plan.spec.dt)
    inputs = jax.device_get(plan.batch())
    for i, r in enumerate(rows):
        r["rollout"] = i
        r["seed"] = cfg.run.seed
        r.update(scenario.describe(*take(inputs, i)[:2]))
    if not writer:
        return rows, {**metrics.summarize(rows), "wall_time_s": wall}
    write_csv(os.path.join(out, "metrics.csv"), rows, ["rollout", "seed", *metrics.METRIC_NAMES, "failure",
                                                        *scenario.DESCRIPTORS])
    np.savez_compressed(os.path.join(out, "trajectories.npz"), **{k: np.asarray(v) for k, v in traj._asdict().items()})
    first = Trajectory(*(np.asarray(x)[0] for x in traj))
    plots.rollout_figure(first, os.path.join(out, "rollout0.png"), figure, title="rollout 0",
                         target_force=cfg.scenario.target_force, force_limit=cfg.scenario.force_limit)
    plots.histograms(rows, os.path.join(out, "histograms.png"))
    summary = metrics.summarize(rows)
    summary["wall_time_s"] = wall
    summary["simulated_s_per_rollout"] = plan.spec.steps * plan.spec.dt
    summary["strategy"] = cfg.run.strategy
    atomic_write(os.path.join(out, "summary.json"), json.dumps(summary, indent=2))
    return rows, summary
