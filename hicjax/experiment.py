"""`hicjax run`: a batch of randomized closed-loop rollouts → a run directory.

The directory holds config.yaml (the resolved config), metrics.csv (one row per rollout), summary.json
(statistics over the rollouts), rollout0.png (the paper-style figure of the first rollout) and
histograms.png.  An existing run directory is never overwritten.
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time

import numpy as np
import yaml

from hicjax import config as config_mod
from hicjax import metrics, plots, rollout
from hicjax.scene import load_scene


def prepare_out_dir(out: str) -> None:
    if os.path.exists(os.path.join(out, "summary.json")):
        raise FileExistsError(f"{out!r} already holds a finished run; choose another --out (runs are never "
                              "overwritten)")
    os.makedirs(out, exist_ok=True)


def atomic_write(path: str, text: str) -> None:
    """Writes text to path through a temporary file and a rename (never a half-written file).  Under
    ``jax.distributed`` only process 0 writes (every process holds the same results)."""
    import jax

    if jax.process_index() != 0:
        return
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def progress_printer(label: str, stream=sys.stderr, unit: str = "rollouts"):
    t0 = time.perf_counter()

    def show(done: int, total: int) -> None:
        el = time.perf_counter() - t0
        eta = el / done * (total - done) if done else float("nan")
        stream.write(f"\r{label}: {done}/{total} {unit}, {el:6.1f} s elapsed, ETA {eta:6.1f} s")
        if done == total:
            stream.write("\n")
        stream.flush()

    return show


def run(cfg: config_mod.Config, out: str, *, progress=None, figure: str = "experiment1") -> tuple[list[dict], dict]:
    """Runs cfg.run.rollouts rollouts and writes the run directory ``out``.  Returns (rows, summary).
    Under ``jax.distributed`` every process computes its share and gets all rows; process 0 writes."""
    import jax

    writer = jax.process_index() == 0
    if writer:
        prepare_out_dir(out)
    atomic_write(os.path.join(out, "config.yaml"), yaml.safe_dump(config_mod.to_dict(cfg), sort_keys=False))
    scene = load_scene()
    rs = rollout.spec(cfg)
    sp = config_mod.study_params(cfg, tuple(scene.mj.jnt_range[0]))
    geo, fn = rollout.for_spec(scene, rs)
    batch = rollout.make_batch(cfg, geo, cfg.run.rollouts, cfg.run.seed)
    t0 = time.perf_counter()
    traj = rollout.run_batch(fn, sp, batch, strategy=cfg.run.strategy, progress=progress)
    wall = time.perf_counter() - t0
    rows = metrics.batch_metrics(traj, dt=rollout.DT, stride=rs.stride, target_force=cfg.scenario.target_force,
                                 scan_T=cfg.scenario.scan_T)
    for i, r in enumerate(rows):
        r["rollout"] = i
        r["seed"] = cfg.run.seed
    if not writer:
        return rows, {**metrics.summarize(rows), "wall_time_s": wall}
    fields = ["rollout", "seed", *metrics.METRIC_NAMES, "failure"]
    with open(os.path.join(out, "metrics.csv.tmp"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    os.replace(os.path.join(out, "metrics.csv.tmp"), os.path.join(out, "metrics.csv"))
    np.savez_compressed(os.path.join(out, "trajectories.npz"), **{k: np.asarray(v) for k, v in traj._asdict().items()})
    first = rollout.Trajectory(*(np.asarray(x)[0] for x in traj))
    plots.rollout_figure(first, os.path.join(out, "rollout0.png"), figure, title="rollout 0")
    plots.histograms(rows, os.path.join(out, "histograms.png"))
    summary = metrics.summarize(rows)
    summary["wall_time_s"] = wall
    summary["simulated_s_per_rollout"] = rs.steps * rollout.DT
    summary["strategy"] = cfg.run.strategy
    atomic_write(os.path.join(out, "summary.json"), json.dumps(summary, indent=2))
    return rows, summary


def summary_table(summary: dict, names=("scan_force_mean", "scan_force_rms_err", "force_peak", "scan_tracking_err",
                                        "scan_progress", "transitions", "null_disturbance", "link_force_peak",
                                        "tau_rate_peak", "passivity")) -> str:
    lines = [f"{'metric':24s} {'mean':>10s} {'min':>10s} {'max':>10s}   (n)"]
    for k in names:
        s = summary.get(k, {})
        if not s.get("n"):
            lines.append(f"{k:24s} {'-':>10s}")
            continue
        lines.append(f"{k:24s} {s['mean']:10.4g} {s['min']:10.4g} {s['max']:10.4g}   ({s['n']})")
    lines.append(f"rollouts: {summary['rollouts']}, failed: {summary['failed']}, wall time {summary['wall_time_s']:.1f} s")
    return "\n".join(lines)
