"""Sweeps: spec validation (each bad input has a clear error), a 2×2 grid with a predictable effect, equality
with separate runs, and resume after an interruption.  The rollouts have the 6 s spec of test_rollout.py, so
in one pytest process they reuse its compiled rollout."""

import copy
import csv
import os

import jax
import numpy as np
import pytest
import yaml

from hicjax.core.config import ConfigError
from hicjax.core.helpers import read_csv
from hicjax.sim.scene import load_scene
from hicjax.cycle import plan
from hicjax.study import experiment, metrics, sweep, sweepspec
from hicjax import cli

QUIET = {"scenario.duration": 6.0, "scenario.known_at": [0.3, 0.3], "scenario.randomize_model": False,
         **{f"scenario.{e}.prob": 0.0 for e in ("push", "sway", "lean", "turn", "sneeze", "grasp", "approach",
                                                 "contact")}}
GRID = {"overrides": QUIET, "axes": {"factors.f_0": [12.0, 20.0], "scenario.target_force": [6.0, 10.0]},
        "rollouts": 2, "seed": 5, "chunk": 3, "objective": {"metric": "scan_force_rms_err", "goal": "min"}}


def test_spec_errors(tmp_path):
    with pytest.raises(ConfigError, match="did you mean axes"):
        sweepspec.Sweep({**GRID, "axis": {}})
    with pytest.raises(ConfigError, match="did you mean factors.f_0"):
        sweepspec.Sweep({**GRID, "axes": {"factors.f0": [1.0]}})
    with pytest.raises(ConfigError, match="expected a number"):
        sweepspec.Sweep({**GRID, "axes": {"factors.f_0": ["high"]}})
    with pytest.raises(ConfigError, match="rollouts: expected an integer"):
        sweepspec.Sweep({**GRID, "rollouts": "four"})
    with pytest.raises(ConfigError, match="the axis is empty"):
        sweepspec.Sweep({**GRID, "axes": {"factors.f_0": []}})
    with pytest.raises(ConfigError, match="at least one point"):
        sweepspec.Sweep({**GRID, "axes": {"factors.f_0": {"linspace": [1.0, 2.0, 0]}}})
    with pytest.raises(ConfigError, match="must be > 0"):
        sweepspec.Sweep({**GRID, "axes": {"factors.r_h": [0.1, -0.2]}})
    with pytest.raises(ConfigError, match="needs low > 0"):
        sweepspec.Sweep({**GRID, "axes": {"factors.p": {"loguniform": [0.0, 4.0], "n": 3}}})
    with pytest.raises(ConfigError, match="rollouts: must be >= 1"):
        sweepspec.Sweep({**GRID, "rollouts": 0})
    with pytest.raises(ConfigError, match="zip needs axes of equal length"):
        sweepspec.Sweep({**GRID, "combine": "zip"} | {"axes": {"factors.f_0": [1.0, 2.0], "factors.p": [4.0]}})
    with pytest.raises(ConfigError, match="run settings are not swept"):
        sweepspec.Sweep({**GRID, "axes": {"run.seed": [1, 2]}})
    with pytest.raises(ConfigError, match="single value belongs in overrides"):
        sweepspec.Sweep({**GRID, "axes": {"factors.f_0": 12.0}})
    with pytest.raises(ConfigError, match="objective.metric .* did you mean scan_force_rms_err"):
        sweepspec.Sweep({**GRID, "objective": {"metric": "scan_force_rms"}})
    with pytest.raises(ConfigError, match="'failed' is not averaged per point"):  # it crashed the sweep's end
        sweepspec.Sweep({**GRID, "objective": {"metric": "failed"}})
    with pytest.raises(ConfigError, match="does not exist"):
        sweepspec.load(str(tmp_path / "missing.yaml"))
    with pytest.raises(ConfigError, match="base config .* does not exist"):
        sweepspec.Sweep({**GRID, "base": "configs/nothing.yaml"})
    assert cli.main(["sweep", str(tmp_path / "missing.yaml")]) == 2


def test_axis_forms_and_grouping():
    sw = sweepspec.Sweep({"axes": {"factors": {"p": {"logspace": [2.0, 8.0, 3]}, "r_h": {"uniform": [0.1, 0.2], "n": 2}},
                               "scenario.duration": [1.0, 2.0]}, "seed": 1})
    np.testing.assert_allclose(sw.axes["factors.p"], [2.0, 4.0, 8.0])
    assert all(0.1 <= v <= 0.2 for v in sw.axes["factors.r_h"])
    assert len(sw.points) == 12 and sw.static_axes == ["scenario.duration"]
    assert len({plan.rollout_spec(c, load_scene()) for c in sw.configs}) == 2, "a static axis: one compile per value"
    again = sweepspec.Sweep({"axes": {"factors": {"p": {"logspace": [2.0, 8.0, 3]}, "r_h": {"uniform": [0.1, 0.2], "n": 2}},
                                  "scenario.duration": [1.0, 2.0]}, "seed": 1})
    assert again.digest() == sw.digest(), "random draws are reproducible from the seed"


def test_memory_check_suggests_a_chunk(tmp_path):
    with pytest.raises(ConfigError, match="use --chunk"):
        sweep.check_memory(traj_bytes=150_000, carry_bytes=20_000, chunk=1_000_000, strategy="loop",
                           available=24 * 2**30)
    sweep.check_memory(traj_bytes=150_000, carry_bytes=20_000, chunk=1000, strategy="loop", available=24 * 2**30)
    sw = sweepspec.Sweep({**GRID, "rollouts": 2_000_000, "chunk": 2_000_000})
    with pytest.raises(ConfigError, match=r"a chunk of 2000000 rollouts needs about .* GiB.*use --chunk \d+"):
        # vmapped, every item holds its simulator state's working set (a sweep's record is folded: small)
        sweep.run(sw, str(tmp_path / "big"), strategy="vmap", log=lambda *_: None)


class Interrupt(Exception):
    pass


@pytest.fixture(scope="module")
def grid(tmp_path_factory):
    """The 2×2 grid, interrupted during its second chunk and then resumed."""
    out = str(tmp_path_factory.mktemp("sweep") / "grid")
    sw = sweepspec.Sweep(GRID)

    def stop(done, total):
        if done == 5:
            raise Interrupt

    with pytest.raises(Interrupt):
        sweep.run(sw, out, progress=stop, log=lambda *_: None)
    first = len(os.listdir(os.path.join(out, "chunks")))
    summary = sweep.run(sw, out, log=lambda *_: None)
    rows, points = read_csv(os.path.join(out, "rollouts.csv")), read_csv(os.path.join(out, "points.csv"))
    return sw, out, first, summary, rows, points


def test_resume_loses_nothing_and_repeats_nothing(grid):
    sw, out, first, summary, rows, _ = grid
    assert first == 1, "the first chunk (3 items) was written before the interruption"
    assert summary["computed_now"] == sw.n_items - 3
    assert sorted((r["point"], r["rollout"]) for r in rows) == [(i, r) for i in range(4) for r in range(2)]
    again = sweep.run(sw, out, log=lambda *_: None)
    assert again["computed_now"] == 0, "a finished sweep recomputes nothing"
    with pytest.raises(FileExistsError, match="not this command's own directory"):
        sweep.run(sweepspec.Sweep({**GRID, "seed": 6}), out, log=lambda *_: None)
    for f in ("spec.yaml", "rollouts.csv", "points.csv", "best.yaml", "sweep.png", "summary.json"):
        assert os.path.getsize(os.path.join(out, f)) > 0


def test_grid_recovers_the_predicted_effects(grid):
    """Larger target force → larger scanning force; the path is designed δ = f/k + f/((1−a_f(f)) K1z) deep,
    so a larger f_0 (smaller a_f at the target) gives a shallower path → smaller ‖p − p_d‖, and a larger
    target force a deeper one.  (Targets above f_0 make the design ill-conditioned: f_0 = 8 N, 13 N gives
    a_f ≈ 0.95 and a path 0.17 m deep — measured, the scan then barely progresses.)"""
    _, _, _, _, _, points = grid
    by = {(p["factors.f_0"], p["scenario.target_force"]): p for p in points}
    for f0 in (12.0, 20.0):
        lo, hi = by[(f0, 6.0)], by[(f0, 10.0)]
        assert hi["scan_force_mean_mean"] > lo["scan_force_mean_mean"] + 2.5
        assert hi["scan_tracking_err_mean"] > lo["scan_tracking_err_mean"]
    for f in (6.0, 10.0):
        assert by[(20.0, f)]["scan_tracking_err_mean"] < by[(12.0, f)]["scan_tracking_err_mean"]
    for p in points:
        assert p["failed"] == 0 and p["rollouts"] == 2
        assert abs(p["scan_force_mean_mean"] - p["scenario.target_force"]) < 3.0
        assert p["scan_force_mean_lo"] <= p["scan_force_mean_mean"] <= p["scan_force_mean_hi"]


FOLDED_SUMS = {"scan_force_mean", "scan_force_rms_err", "scan_tracking_err", "guiding_effort", "null_leakage",
               "null_force_change"}


def test_sweep_points_equal_separate_runs(grid, tmp_path):
    sw, _, _, _, rows, _ = grid
    for i in (0, 3):
        cfg = copy.deepcopy(sw.configs[i])
        cfg.run.rollouts, cfg.run.seed = sw.rollouts, sw.seed
        alone, _ = experiment.run(cfg, str(tmp_path / f"point{i}"))
        mine = sorted((r for r in rows if r["point"] == i), key=lambda r: r["rollout"])
        for a, b in zip(alone, mine):  # a sweep folds its record on the device: float sums to float32 rounding
            for k in metrics.METRIC_NAMES:
                if k in FOLDED_SUMS:
                    np.testing.assert_allclose(b[k], a[k], rtol=1e-5, err_msg=f"{i} {k}")
                else:
                    assert a[k] == b[k] or (np.isnan(a[k]) and np.isnan(b[k])), (i, k, a[k], b[k])


def test_best_yaml_is_a_config_hicjax_run_accepts(grid):
    from hicjax.core import config

    sw, out, _, summary, _, _ = grid
    cfg = config.load(os.path.join(out, "best.yaml"))
    best = summary["best"][0]
    assert cfg.factors.f_0 == best["factors.f_0"] and cfg.scenario.target_force == best["scenario.target_force"]
    means = [p["scan_force_rms_err_mean"] for p in summary["best"]]
    assert means == sorted(means)
    assert yaml.safe_load(open(os.path.join(out, "spec.yaml")))["points"] == sw.points


def test_variants_are_named_points_of_a_sweep():
    spec = {"overrides": QUIET, "variants": {"default": {}, "hard": {"modes": {"switching": "hard"}},
                                             "no_tau_d": {"controller.tau_d": False}}, "rollouts": 2}
    sw = sweepspec.Sweep(spec)
    assert sw.points == [{"variant": "default"}, {"variant": "hard"}, {"variant": "no_tau_d"}]
    assert [c.modes.switching for c in sw.configs] == ["smooth", "hard", "smooth"]
    assert [c.controller.tau_d for c in sw.configs] == [True, True, False]
    assert sw.configs[0].scenario.duration == 6.0, "the spec's overrides apply to every variant"
    assert len({plan.rollout_spec(c, load_scene()) for c in sw.configs}) == 1, "traced fields only: one compile"
    with pytest.raises(ConfigError, match="either axes or variants"):
        sweepspec.Sweep({**spec, "axes": {"factors.f_0": [1.0]}})
    with pytest.raises(ConfigError, match=r"variants.hard: unknown config key 'modes.switch'.*modes.switching"):
        sweepspec.Sweep({**spec, "variants": {"hard": {"modes.switch": "hard"}}})
    with pytest.raises(ConfigError, match="not one of"):
        sweepspec.Sweep({**spec, "variants": {"hard": {"modes.switching": "abrupt"}}})
    study = sweepspec.load(os.path.join(os.path.dirname(__file__), "..", "sweeps", "study.yaml"))
    assert study.points[0] == {"variant": "default"} and len(study.points) == 17


def test_a_study_of_variants_and_its_report(tmp_path):
    """Two variants on common random numbers, then hicjax report: the table has a row per variant, and the
    variants differ where they must (hard switching: larger torque steps at mode changes)."""
    from hicjax import report

    spec = {"overrides": {**QUIET, "scenario.approach.prob": 1.0, "scenario.approach.onset": [2.5, 2.5],
                          "scenario.contact.prob": 1.0, "scenario.contact.onset": [4.5, 4.5]},
            "variants": {"default": {}, "hard_switching": {"modes.switching": "hard", "modes.handover_time": 0.0,
                                                           "controller.stiffness_filter": 0.0}},  # study.yaml also drops damping_rate
            "rollouts": 1, "seed": 2}
    out = str(tmp_path / "study")
    sweep.run(sweepspec.Sweep(spec), out, log=lambda *_: None)
    text = report.report([out], str(tmp_path / "docs"))
    study, crossings, paired = (text.split("\n\n")[i] for i in (2, 5, 7))
    rows = lambda part: [line for line in part.splitlines() if line.startswith(("| default", "| hard_switching"))]
    assert [r.split(" |")[0] for r in rows(study)] == ["| default", "| hard_switching"]
    assert all(r.endswith("0/1 |") for r in rows(study)), "no failure in either"
    assert [r.split(" |")[0] for r in rows(crossings)] == ["| default", "| hard_switching"], "crossings per variant"
    assert "Paired differences to `default`" in text and len(rows(paired)) == 1, \
        "one paired row (hard_switching − default); one scenario gives no interval"
    assert os.path.getsize(tmp_path / "docs" / "study.png") > 0
    assert (tmp_path / "docs" / "report.md").read_text().startswith("<!-- written by: hicjax report")
    with open(os.path.join(out, "points.csv"), newline="") as fh:
        pts = {r["variant"]: r for r in csv.DictReader(fh)}
    assert float(pts["hard_switching"]["tau_rate_peak_mean"]) > float(pts["default"]["tau_rate_peak_mean"])
    with pytest.raises(FileNotFoundError, match="neither a study"):
        report.report([str(tmp_path)], str(tmp_path / "docs"))


def test_a_vmapped_sweep_overlaps_chunks_and_keeps_them_in_order(tmp_path):
    """The vmapped path (a GPU's): chunk k + 1 runs on the device thread while the host writes chunk k.  On 30-cycle
    rollouts on the CPU: interrupted after its first chunk, it keeps that chunk and resumes; its files hold the
    items in order; its rows equal the same items run as one plain batch of the same compiled program; the log
    gives each chunk's device and host seconds apart; the batched program is traced once, by the chunk's sizing,
    and its compile reuses that trace."""
    spec = {"overrides": {"scenario.duration": 0.03, "scenario.known_at": [0.0, 0.01]},
            "variants": {"default": {}, "stiff": {"controller.K2g": 80.0}}, "rollouts": 3, "seed": 4, "chunk": 2}
    out, lines = str(tmp_path / "vm"), []

    def stop(done, total):
        if done >= 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        sweep.run(sweepspec.Sweep(spec), out, strategy="vmap", progress=stop, log=lines.append)
    assert sorted(os.listdir(os.path.join(out, "chunks"))) == ["00000.csv"], "the finished chunk is kept"
    summary = sweep.run(sweepspec.Sweep(spec), out, strategy="vmap", log=lines.append)
    assert summary["computed_now"] == 4 and summary["device_s"] > 0 and summary["env_steps"] == 4 * 30
    chunk_lines = [ln for ln in lines if ln.startswith("chunk ")]
    assert len(chunk_lines) == 3 and all("device" in ln and "host" in ln for ln in chunk_lines)
    order = [(int(r["point"]), int(r["rollout"])) for f in sorted(os.listdir(os.path.join(out, "chunks")))
             for r in csv.DictReader(open(os.path.join(out, "chunks", f)))]
    assert order == [(i, r) for i in range(2) for r in range(3)]
    from hicjax.cycle import batch

    ahead = [k for k in batch.TRACE_AHEAD_S if k[1] == "vmap"]
    assert ahead and not batch._TRACED, "every trace made for the sizing was taken by its compile"
    assert all(batch.COMPILE_S[k] >= batch.TRACE_AHEAD_S[k] > 0 for k in ahead), "the trace counts as compiling"
    assert 0 <= summary["sizing_s"] and summary["device_s"] > 0
    sw = sweepspec.Sweep(spec)
    rows = {(r["point"], r["rollout"]): r for r in read_csv(os.path.join(out, "rollouts.csv"))}
    for i in range(2):
        pl = plan.make_plan(sw.configs[i], fold=True)
        b = pl.batch(3, 4)
        for first in (0, 2):  # as the sweep's chunks of 2 (the same padded shapes: the same program)
            part = jax.tree_util.tree_map(lambda x: np.asarray(x)[first:first + 2], b)
            tr = batch.run_batch(pl.rollout, pl.params, part, strategy="vmap", pad_to=2)
            for j, m in enumerate(metrics.batch_metrics(tr, sw.configs[i], pl.spec.dt)):
                r = rows[(i, first + j)]
                for k in metrics.METRIC_NAMES:
                    assert r[k] == m[k] or (np.isnan(r[k]) and np.isnan(m[k])), (i, first + j, k, r[k], m[k])
