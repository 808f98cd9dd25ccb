"""Tuning: spec errors, parameter transforms, resume and divergence of the optimizer loop (the engines
against float64 finite differences and a problem with a known optimum are in test_gradients.py)."""

import json
import os

import jax.numpy as jnp
import numpy as np
import pytest

from hicjax import objective, tune
from hicjax.config import EVENTS, ConfigError


def quiet(duration, **extra):
    return {"scenario.duration": duration, "scenario.known_at": [0.02, 0.02], "scenario.randomize_model": False,
            **{f"scenario.{e}.prob": 0.0 for e in EVENTS}, **extra}


def test_spec_errors(tmp_path):
    base = {"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}}}
    with pytest.raises(ConfigError, match="did you mean params"):
        objective.Tune({**base, "param": {}})
    with pytest.raises(ConfigError, match="did you mean controller.K2g"):
        objective.Tune({**base, "params": {"controller.K2": {"bounds": [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match="only continuous traced fields"):
        objective.Tune({**base, "params": {"controller.damping": {"bounds": [0.0, 1.0]}}})
    with pytest.raises(ConfigError, match="only continuous traced fields"):
        objective.Tune({**base, "params": {"scenario.duration": {"bounds": [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match="low < high"):
        objective.Tune({**base, "params": {"controller.K2g": {"bounds": [100.0, 10.0]}}})
    with pytest.raises(ConfigError, match="strictly inside the bounds"):
        objective.Tune({**base, "params": {"controller.K2g": {"bounds": [60.0, 100.0]}}})
    with pytest.raises(ConfigError, match="log scale needs low > 0"):
        objective.Tune({**base, "params": {"factors.x_top": {"bounds": [-0.1, 0.2], "scale": "log"}}})
    with pytest.raises(ConfigError, match="did you mean force_err"):
        objective.Tune({**base, "weights": {"force_error": 1.0}})
    with pytest.raises(ConfigError, match="held-out"):
        objective.Tune({**base, "seed": 3, "eval": {"seed": 3}})
    with pytest.raises(ConfigError, match="steps: must be >= 1"):
        objective.Tune({**base, "steps": 0})
    with pytest.raises(ConfigError, match="does not exist"):
        objective.load(str(tmp_path / "none.yaml"))
    bad = tmp_path / "exp.yaml"
    bad.write_text("params: {controller.K2g: {bounds: [10.0, 100.0]}}\nweights: {null_disturbance: 1.0e5}\n")
    with pytest.raises(ConfigError, match=r"write 1.0e\+5"):  # YAML 1.1 reads 1.0e5 as a string
        objective.load(str(bad))
    here = os.path.dirname(os.path.abspath(__file__))
    for name in ("tune_gains.yaml", "tune_thresholds.yaml"):  # the shipped specs load
        objective.load(os.path.join(here, "..", "sweeps", name))


def test_parameter_transforms_stay_in_bounds():
    tu = objective.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]},
                                                       "factors.p": {"bounds": [2.0, 12.0], "scale": "linear"},
                                                       "controller.K1g": {"bounds": [0.5, 2.0]}}})
    z0 = tu.z0()
    v0 = tu.values(z0)
    assert abs(float(v0["controller.K2g"]) - 50.0) < 1e-3 and abs(float(v0["factors.p"]) - 6.0) < 1e-4
    assert abs(float(v0["controller.K1g"]) - 1.0) < 1e-5, "a vector field is tuned as a scale, starting at 1"
    for big in (-40.0, 40.0):
        v = tu.values({k: jnp.float32(big) for k in z0})
        tol = 1 + 1e-6  # float32 rounding of exp(log high)
        assert 10.0 / tol <= float(v["controller.K2g"]) <= 100.0 * tol and 2.0 <= float(v["factors.p"]) <= 12.0 * tol
    cfg = tu.config_at({k: jnp.float32(1.0) for k in z0})
    assert cfg.controller.K1g[0] == pytest.approx(1500.0 * float(tu.values({k: jnp.float32(1.0) for k in z0})
                                                                 ["controller.K1g"]), rel=1e-5)
    assert tu.base_cfg.scenario.path_depth > 0, "the scan path is fixed at the base design"


def _fake_tune(tmp_path, name, steps=6):
    """A tuning run whose batch gradient is a quadratic bowl in z (the loop's logic, no simulation)."""
    tu = objective.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}},
                    "steps": steps, "batch": 1, "checkpoint_every": 1, "lr": 0.3})
    return tu, str(tmp_path / name)


def bowl(z, b):
    x = z["controller.K2g"]
    return float((x - 1.0) ** 2), {"force_err": float((x - 1.0) ** 2)}, {"controller.K2g": 2.0 * (x - 1.0)}, 0


def test_resume_continues_from_the_checkpoint(tmp_path):
    tu, out = _fake_tune(tmp_path, "a")
    whole = tune.run(tu, out, gradient=bowl, log=lambda *_: None)
    tu2, out2 = _fake_tune(tmp_path, "b")
    calls = []

    def interrupted(z, b):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(1)
        return bowl(z, b)

    with pytest.raises(KeyboardInterrupt):
        tune.run(tu2, out2, gradient=interrupted, log=lambda *_: None)
    assert json.load(open(os.path.join(out2, "checkpoint.json")))["step"] == 3
    seen = []
    resumed = tune.run(tu2, out2, gradient=lambda z, b: (seen.append(1), bowl(z, b))[1], log=lambda *_: None)
    assert len(seen) == 3, "only the missing steps run"
    assert resumed["final_z"] == whole["final_z"], "resuming gives the uninterrupted result exactly"
    with pytest.raises(FileExistsError, match="not this command's own directory"):
        tune.run(objective.Tune({"overrides": quiet(1.0), "params": {"factors.p": {"bounds": [2.0, 12.0]}}}), out2,
                 gradient=bowl, log=lambda *_: None)


def test_diverging_run_is_reported_and_stops(tmp_path):
    tu, out = _fake_tune(tmp_path, "nan", steps=10)
    n = []

    def diverging(z, b):
        n.append(1)
        if len(n) > 2:
            return float("nan"), {"force_err": float("nan")}, None, 1
        return bowl(z, b)

    msgs = []
    res = tune.run(tu, out, gradient=diverging, log=msgs.append)
    assert res["status"] == "diverged" and len(n) == 2 + tune.MAX_BAD_STEPS
    assert any("diverged" in m for m in msgs)
    assert res["best"]["step"] == 1 and np.isfinite(res["final_z"]["controller.K2g"])
    assert os.path.exists(os.path.join(out, "best.yaml")) and os.path.exists(os.path.join(out, "result.json"))


def test_report_of_a_tuning_directory(tmp_path):
    """hicjax report on a tuning directory: the held-out table and the figure (training curve, held-out bars)."""
    from hicjax import report

    d = tmp_path / "tune"
    d.mkdir()
    hist = [{"step": i, "objective": 3.0 - 0.1 * i} for i in range(5)]
    rows = [{"candidate": c, "objective_mean": m, "objective_ci95": [m - 0.5, m + 0.5], "nonfinite": 0,
             "term_force_err": m, "controller.K2g": k} for c, m, k in (("base config", 3.0, 50.0), ("tuned", 2.5, 70.0))]
    (d / "result.json").write_text(json.dumps({"history": hist}))
    (d / "evaluation.json").write_text(json.dumps(rows))
    text = report.report([str(d)], str(tmp_path / "docs"))
    assert "| tuned |" in text and "| base config |" in text
    assert os.path.getsize(tmp_path / "docs" / "tune.png") > 0
