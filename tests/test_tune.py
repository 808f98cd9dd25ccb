"""Tuning: spec errors, parameter transforms, resume and divergence of the optimizer loop, the baselines on a
constructed problem, the held-out evaluation's pairing (the engines against float64 finite differences and a
problem with a known optimum are in test_gradients.py)."""

import csv
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml
from scipy.stats import norm

from hicjax.core.config import EVENTS, ConfigError
from hicjax.study.statistics import paired
from hicjax.tuning import engines, objective, search, selection, tune, tunespec
from hicjax.tuning.tunespec import TuneError


def quiet(duration, **extra):
    return {"scenario.duration": duration, "scenario.known_at": [0.02, 0.02], "scenario.randomize_model": False,
            **{f"scenario.{e}.prob": 0.0 for e in EVENTS}, **extra}


def test_spec_errors(tmp_path):
    base = {"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}}}
    with pytest.raises(ConfigError, match="did you mean params"):
        tunespec.Tune({**base, "param": {}})
    with pytest.raises(ConfigError, match="did you mean controller.K2g"):
        tunespec.Tune({**base, "params": {"controller.K2": {"bounds": [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match="only continuous traced fields"):
        tunespec.Tune({**base, "params": {"controller.damping": {"bounds": [0.0, 1.0]}}})
    with pytest.raises(ConfigError, match="only continuous traced fields"):
        tunespec.Tune({**base, "params": {"scenario.duration": {"bounds": [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match="low < high"):
        tunespec.Tune({**base, "params": {"controller.K2g": {"bounds": [100.0, 10.0]}}})
    with pytest.raises(ConfigError, match="strictly inside the bounds"):
        tunespec.Tune({**base, "params": {"controller.K2g": {"bounds": [60.0, 100.0]}}})
    with pytest.raises(ConfigError, match="log scale needs low > 0"):
        tunespec.Tune({**base, "params": {"factors.x_top": {"bounds": [-0.1, 0.2], "scale": "log"}}})
    with pytest.raises(ConfigError, match="did you mean force_err"):
        tunespec.Tune({**base, "weights": {"force_error": 1.0}})
    with pytest.raises(ConfigError, match="must differ"):
        tunespec.Tune({**base, "seed": 3, "eval": {"seed": 3}})
    with pytest.raises(ConfigError, match="must differ"):
        tunespec.Tune({**base, "seed": 3, "validation": {"seed": 3}})
    with pytest.raises(ConfigError, match="is a scalar"):
        tunespec.Tune({**base, "params": {"controller.K2g[0]": {"bounds": [10.0, 100.0]}}})
    with pytest.raises(ConfigError, match="must lie in"):
        tunespec.Tune({**base, "params": {"controller.K1g[4:9]": {"bounds": [0.5, 2.0]}}})
    with pytest.raises(ConfigError, match="overlaps"):
        tunespec.Tune({**base, "params": {"controller.K1g[0:3]": {"bounds": [0.5, 2.0]},
                                           "controller.K1g[2]": {"bounds": [0.5, 2.0]}}})
    with pytest.raises(ConfigError, match="estimator"):
        tunespec.Tune({**base, "estimator": "sgd"})
    # each end of a box must be a value its field accepts, checked at load (not after the tuning)
    with pytest.raises(TuneError, match=r"params.thresholds.a_ft.bounds: the end 1.5 .*must lie in \[0, 1\]"):
        tunespec.Tune({**base, "estimator": "mixed", "params": {"thresholds.a_ft": {"bounds": [0.2, 1.5]}}})
    with pytest.raises(TuneError, match=r"params.controller.K2g.bounds: the end -10.*must be > 0"):
        tunespec.Tune({**base, "params": {"controller.K2g": {"bounds": [-10.0, 200.0], "scale": "linear"}}})
    with pytest.raises(TuneError, match=r"params.tank.T0.bounds: the end 20.*T0 <= T_max"):
        tunespec.Tune({**base, "params": {"tank.T0": {"bounds": [1.0, 20.0]}}})
    with pytest.raises(TuneError, match=r"params.factors.x_top.bounds: the end -0.1 .*greater than factors.x_bottom"):
        tunespec.Tune({**base, "params": {"factors.x_top": {"bounds": [-0.1, 0.2]}}})
    with pytest.raises(TuneError, match=r"at the corner .*factors.x_top.: 0.01, .factors.x_bottom.: 0.02"):
        tunespec.Tune({**base, "params": {"factors.x_top": {"bounds": [0.01, 0.2], "scale": "linear"},
                                          "factors.x_bottom": {"bounds": [-0.2, 0.02], "scale": "linear"}}})
    with pytest.raises(TuneError, match="pathwise cannot move thresholds.a_ft.*exactly 0"):
        tunespec.Tune({**base, "params": {"thresholds.a_ft": {"bounds": [0.2, 0.8]}}})
    for switching in ("smooth", "hard"):  # under hard switching the schedule's steps compare with them too
        tu = tunespec.Tune({**base, "overrides": quiet(1.0, **{"modes.switching": switching}), "estimator": "mixed",
                            "params": {"thresholds.a_ft": {"bounds": [0.2, 0.8]}, "controller.K2g": {"bounds": [10, 99]}}})
        assert [p.switch_only for p in tu.params] == [True, False], switching
    with pytest.raises(ConfigError, match="search.grid"):
        tunespec.Tune({**base, "search": {"grid": ["factors.p"]}})
    with pytest.raises(ConfigError, match="search.grid: expected a list of distinct tuned parameters"):
        tunespec.Tune({**base, "search": {"grid": [["controller.K2g"]]}})
    with pytest.raises(ConfigError, match="search.grid: expected a list of distinct"):
        tunespec.Tune({**base, "search": {"grid": ["controller.K2g", "controller.K2g"]}})
    with pytest.raises(ConfigError, match="every weight is 0"):
        tunespec.Tune({**base, "weights": {"force_err": 0.0, "over_force": 0}})
    with pytest.raises(ConfigError, match="steps: must be >= 1"):
        tunespec.Tune({**base, "steps": 0})
    with pytest.raises(ConfigError, match="does not exist"):
        tunespec.load(str(tmp_path / "none.yaml"))
    bad = tmp_path / "exp.yaml"
    bad.write_text("params: {controller.K2g: {bounds: [10.0, 100.0]}}\nweights: {null_leakage: 1.0e5}\n")
    with pytest.raises(ConfigError, match=r"write 1.0e\+5"):  # YAML 1.1 reads 1.0e5 as a string
        tunespec.load(str(bad))
    here = os.path.dirname(os.path.abspath(__file__))
    for name in ("tune.yaml", "tune_cpu.yaml", "tune_gpu.yaml", "tune_quality.yaml", "tune_comfort.yaml"):  # they load
        tunespec.load(os.path.join(here, "..", "sweeps", name))


def test_parameter_transforms_stay_in_bounds():
    tu = tunespec.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]},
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
    assert tu.base_cfg.scenario.path_depth == 0, "the scan path's depth follows each candidate (not pinned)"
    parts = tunespec.Tune({"overrides": quiet(1.0), "estimator": "mixed", "params": {
                                                               "controller.K1g[0:2]": {"bounds": [0.5, 2.0]},
                                                               "controller.K1g[2]": {"bounds": [0.5, 2.0]},
                                                               "factors.p_scale[3]": {"bounds": [0.5, 2.0]},
                                                               "thresholds.a_ft": {"bounds": [0.2, 0.8]}}})
    z = {k: jnp.float32(0.0) for k in parts.z0()}
    z["controller.K1g[2]"] = jnp.float32(parts.params[1].z_of(1.5))
    cfg = parts.config_at(z)
    s_xy = float(parts.values(z)["controller.K1g[0:2]"])
    np.testing.assert_allclose(cfg.controller.K1g, [1500 * s_xy, 1500 * s_xy, 2250.0, 100.0, 100.0, 100.0], rtol=1e-5)
    assert cfg.factors.p_scale[3] == pytest.approx(float(parts.values(z)["factors.p_scale[3]"]), rel=1e-6)
    assert cfg.factors.p_scale[:3] == [1.0, 1.0, 1.0]
    assert [p.switch_only for p in parts.params] == [False, False, False, True], "thresholds move only mode switches"


def _fake_tune(tmp_path, name, steps=6, **extra):
    """A tuning run whose batch gradient is a quadratic bowl in z (the loop's logic, no simulation)."""
    tu = tunespec.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}},
                         "steps": steps, "batch": 1, "checkpoint_every": 1, "lr": 0.3,
                         "validation": {"rollouts": 2, "every": 2}, **extra})
    return tu, str(tmp_path / name)


def bowl(z, b, step=0):
    x = z["controller.K2g"]
    return float((x - 1.0) ** 2), {"force_err": float((x - 1.0) ** 2)}, {"controller.K2g": 2.0 * (x - 1.0)}, 0, 1


def bowl_values(z, b):
    """Per-rollout values of the bowl on a batch (n,), no events."""
    n = b.keys.shape[0]
    return np.full(n, float((z["controller.K2g"] - 1.0) ** 2)), {k: np.zeros(n) for k in objective.EVENTS}


def test_resume_continues_from_the_checkpoint(tmp_path):
    tu, out = _fake_tune(tmp_path, "a")
    whole = tune.run(tu, out, gradient=bowl, values=bowl_values, log=lambda *_: None)
    tu2, out2 = _fake_tune(tmp_path, "b")
    calls = []

    def interrupted(z, b, step):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(1)
        return bowl(z, b)

    with pytest.raises(KeyboardInterrupt):
        tune.run(tu2, out2, gradient=interrupted, values=bowl_values, log=lambda *_: None)
    assert json.load(open(os.path.join(out2, "checkpoint.json")))["step"] == 3
    seen = []
    resumed = tune.run(tu2, out2, gradient=lambda z, b, step: (seen.append(1), bowl(z, b))[1], values=bowl_values,
                       log=lambda *_: None)
    assert len(seen) == 3, "only the missing steps run"
    assert resumed["final_z"] == whole["final_z"], "resuming gives the uninterrupted result exactly"
    assert resumed["validations"] == whole["validations"] and [v["step"] for v in whole["validations"]] == [0, 2, 4, 6]
    assert whole["best"]["objective"] == min(v["objective"] for v in whole["validations"]) < whole["validations"][0]["objective"]
    assert whole["env_steps"] == 6 * tu.rollout_steps()
    with pytest.raises(FileExistsError, match="not this command's own directory"):
        tune.run(tunespec.Tune({"overrides": quiet(1.0), "params": {"factors.p": {"bounds": [2.0, 12.0]}}}), out2,
                 gradient=bowl, values=bowl_values, log=lambda *_: None)


def test_diverging_run_is_reported_and_stops(tmp_path):
    tu, out = _fake_tune(tmp_path, "nan", steps=10)
    n = []

    def diverging(z, b, step):
        n.append(1)
        if len(n) > 2:
            return float("nan"), {"force_err": float("nan")}, None, 1, 1
        return bowl(z, b)

    msgs = []
    res = tune.run(tu, out, gradient=diverging, values=bowl_values, log=msgs.append)
    assert res["status"] == "diverged" and len(n) == 2 + tune.MAX_BAD_STEPS
    assert any("diverged" in m for m in msgs)
    assert res["best"]["step"] == 2 and res["final_z"] == json.load(open(os.path.join(out, "result.json")))["final_z"]
    history = list(csv.DictReader(open(os.path.join(out, "history.csv"))))  # the rollouts dropped, per step
    assert [int(r["bad_rollouts"]) for r in history] == [0, 0] + [1] * tune.MAX_BAD_STEPS
    best = yaml.safe_load(open(os.path.join(out, "best.yaml")))
    assert best["controller"]["K2g"] == pytest.approx(res["best"]["values"]["controller.K2g"], rel=1e-5)


def test_selection_refuses_candidates_with_more_hard_limit_events():
    ev = lambda force, stop=0: {"ev_force": force, "ev_stop": stop, "ev_joint": 0, "ev_nonfinite": 0}
    base = {"objective": 1.0, "by_event": ev(2)}
    assert selection.better({"objective": 0.5, "by_event": ev(2)}, base, base)
    assert not selection.better({"objective": 0.1, "by_event": ev(3)}, None, base), "a lower objective does not buy a crossing"
    assert not selection.better({"objective": 0.1, "by_event": ev(0, 1)}, None, base), \
        "fewer force-limit crossings do not buy a Franka stop"
    assert not selection.better({"objective": 1.5, "by_event": ev(0)}, base, base)
    with pytest.raises(TuneError, match="rerun it with --force"):
        selection.better({"objective": 0.5, "events": 0}, None, base)  # a validation saved without per-limit counts


def test_validator_counts_each_hard_limit_apart_and_a_nonfinite_rollout_as_one():
    tu = tunespec.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 200.0]}},
                         "validation": {"rollouts": 4}})
    values = lambda z, b: (np.array([1.0, np.nan, 2.0, 3.0]), {
        "ev_force": np.array([1.0, 0.0, 1.0, 0.0]), "ev_stop": np.array([1.0, 0.0, 0.0, 0.0]),
        "ev_joint": np.zeros(4), "ev_nonfinite": np.zeros(4)})
    r = selection.Validator(tu, "loop", values)(tu.z0())
    assert r["by_event"] == {"ev_force": 2, "ev_stop": 1, "ev_joint": 0, "ev_nonfinite": 1}
    assert r["events"] == 3 and r["objective"] == 2.0


TARGET = {"controller.K1g[2]": 1.6, "controller.K2g": 80.0, "factors.f_0": 9.0}


def _bowl_problem(tmp_path):
    """A constructed problem with a known optimum (TARGET, inside the boxes), the per-rollout value a quadratic
    in log-parameters plus a per-scenario offset, so candidates must be compared on the same scenarios."""
    tu = tunespec.Tune({"overrides": quiet(1.0), "params": {
        "controller.K1g[2]": {"bounds": [0.4, 2.5]}, "controller.K2g": {"bounds": [10.0, 200.0]},
        "factors.f_0": {"bounds": [6.0, 30.0]}}, "steps": 10, "batch": 4, "validation": {"rollouts": 4, "every": 2}})

    def values(z, b):
        v = tu.values(z)
        base = sum(float(np.log(v[k] / t)) ** 2 for k, t in TARGET.items())
        offset = np.asarray(b.keys[:, -1], float) % 7  # the scenario's own difficulty
        return base + offset, {k: np.zeros(len(offset)) for k in objective.EVENTS}

    return tu, values


def test_cmaes_and_random_search_approach_a_known_optimum(tmp_path):
    tu, values = _bowl_problem(tmp_path)
    score = lambda z, b: float(np.mean(values(z, b)[0]))
    base_val = selection.Validator(tu, "loop", values)(tu.z0())
    out = {}
    for m in search.METHODS:
        out[m] = search.run(tu, m, str(tmp_path), budget_rollouts=4 * 200, checkpoints=5, base_validation=base_val,
                            strategy="loop", log=lambda *_: None, score=score, values=values)
    gain = lambda r: base_val["objective"] - r["best"]["objective"]
    offset = base_val["objective"] - sum(np.log(tu.values(tu.z0())[k] / t) ** 2 for k, t in TARGET.items())
    lam = search.population(tu)
    assert 200 - lam < out["cmaes"]["candidates"] <= 200, "the whole generations that fit the budget"
    assert len(out["cmaes"]["validations"]) == 5
    assert out["cmaes"]["best"]["objective"] - offset < 0.02, "CMA-ES reaches the optimum"
    found = out["cmaes"]["best"]["values"]
    assert all(abs(np.log(found[k] / t)) < 0.1 for k, t in TARGET.items())
    assert gain(out["random"]) > 0 and gain(out["grid"]) > 0
    # resuming replays the saved scores: nothing is simulated again and the result is the same
    again = search.run(tu, "cmaes", str(tmp_path), budget_rollouts=4 * 200, checkpoints=5, base_validation=base_val,
                       strategy="loop", log=lambda *_: None, score=lambda z, b: 1 / 0, values=values)
    assert again["best"] == out["cmaes"]["best"]


def test_evaluation_pairs_every_candidate_on_the_same_scenarios(tmp_path):
    tu, values = _bowl_problem(tmp_path)
    seen = []

    def recording(z, b):
        seen.append(np.asarray(b.keys).copy())
        return values(z, b)

    z_t = {k: float(p.z_of(TARGET[k])) for k, p in zip(TARGET, tu.params)}
    rows = tune.evaluate(tu, {"base config": {k: float(v) for k, v in tu.z0().items()}, "tuned": z_t},
                         values=recording, log=lambda *_: None)
    assert len(seen) == 2 and np.array_equal(seen[0], seen[1]), "the same held-out scenarios for every candidate"
    held = tu.plan().batch(tu.eval_rollouts, tu.eval_seed)
    assert np.array_equal(seen[0], np.asarray(held.keys)) and not np.array_equal(
        seen[0], np.asarray(tu.plan().batch(tu.eval_rollouts, tu.seed).keys)), "held-out, not training, scenarios"
    base_rows = values(tu.z0(), held)[0]
    gain = float(np.mean(values({k: jnp.float32(v) for k, v in z_t.items()}, held)[0] - base_rows))
    r = rows[1]
    assert r["diff_mean"] == pytest.approx(gain, rel=1e-5) and r["excludes_zero"], (
        "the per-scenario offsets cancel in the pairing: the interval is the point")
    assert rows[0]["diff_mean"] == 0.0 and r["n"] == tu.eval_rollouts
    assert len(r["values"]) == tu.eval_rollouts, "each candidate keeps its objective per held-out scenario"
    (back,) = tune.versus(rows, "tuned")
    assert back["candidate"] == "base config" and back["diff_mean"] == pytest.approx(-gain, rel=1e-5), (
        "any two candidates pair on the kept per-scenario values: the base against the tuned one is −gain")


def test_report_of_a_tuning_directory(tmp_path):
    """hicjax report on a tuning directory: the held-out table and the figure (validation curves, paired bars)."""
    from hicjax import report

    d = tmp_path / "tune"
    d.mkdir()
    rows = [{"candidate": c, "objective_mean": m, "objective_ci95": [m - 0.5, m + 0.5], "diff_mean": m - 3.0,
             "diff_ci95": [m - 3.2, m - 2.8], "d_z": 1.0, "p": 0.01, "excludes_zero": c != "base config", "n": 8,
             "nonfinite": 0, "term_force_err": m, "controller.K2g": k}
            for c, m, k in (("base config", 3.0, 50.0), ("gradient (pathwise)", 2.5, 70.0))]
    curves = {"gradient": [[0, 3.0], [100, 2.6]], "cmaes": [[0, 3.0], [100, 2.8]]}
    (d / "evaluation.json").write_text(json.dumps({"rows": rows, "curves": curves, "half_gain": {"gradient": 100,
                                       "cmaes": None}, "wall_s": {"gradient": 1.0}, "eval_rollouts": 8,
                                       "budget_env_steps": 100}))
    text = report.report([str(d)], str(tmp_path / "docs"))
    assert "| gradient (pathwise) |" in text and "| base config |" in text and "**-0.5 [-0.7, -0.3]**" in text
    assert "| cmaes | nan | never |" in text
    assert os.path.getsize(tmp_path / "docs" / "tune.png") > 0


def test_candidates_scored_together_match_one_at_a_time():
    """engines.over_candidates on vmap: 5 parameter sets in groups of 2 (the last padded) give each set's
    per-rollout values on the same rollouts, as one over_batch per set does."""
    from hicjax.sim.scenario import Batch

    fn = lambda z, sc, var, key: (z["a"] * sc + z["b"] * var + key[0], {"term": z["a"] * sc})
    b = Batch(scenarios=jnp.arange(3.0), variations=jnp.array([1.0, -1.0, 2.0]), keys=jnp.ones((3, 2)))
    zs = [{"a": jnp.float32(i), "b": jnp.float32(10.0 * i)} for i in range(5)]
    together = engines.over_candidates(fn, zs, b, "vmap", group=2)
    alone = [engines.over_batch(fn, z, b, "vmap") for z in zs]
    assert len(together) == 5
    for t, a in zip(together, alone):
        np.testing.assert_allclose(t[0], a[0])
        np.testing.assert_allclose(t[1]["term"], a[1]["term"])
    np.testing.assert_allclose(together[4][0], 4 * np.arange(3.0) + 40 * np.array([1.0, -1.0, 2.0]) + 1)


SLOPE = {"controller.K2g": 1.0, "factors.f_0": -0.5, "thresholds.a_ft": 0.8}  # of the constructed objective in z


def _constructed(tu):
    """Per-rollout functions of a constructed objective, as the rollout's would be called by the estimator:
    F_i(z) = Σ_k (s_k + e_ik) z_k (linear in K2g, f_0 and a_ft, each rollout its own slopes e_ik ~ N(0, 0.3²))
    + H(z_K1z − c_i), a jump at a rollout's own c_i ~ U(±0.5) about z0.  The exact pathwise derivative of the
    linear part, 0 for the jump, and a made-up 123 for the threshold (which the estimator must not use)."""
    z0 = float(tu.z0()["controller.K1g[2]"])

    def parts(key):
        r = np.random.default_rng(int(np.asarray(key)[-1]))
        return {k: s + 0.3 * r.standard_normal() for k, s in SLOPE.items()}, z0 + r.uniform(-0.5, 0.5)

    def value(z, sc, var, key):
        slopes, c = parts(key)
        v = sum(slopes[k] * float(z[k]) for k in SLOPE) + float(float(z["controller.K1g[2]"]) > c)
        return v, {"force_err": v}

    def grad(z, sc, var, key, names=None):
        v, terms = value(z, sc, var, key)
        slopes = parts(key)[0]
        return v, terms, {**slopes, "controller.K1g[2]": 0.0, "thresholds.a_ft": 123.0}

    return value, grad, parts


def test_alpha_blend_on_the_production_path_picks_what_each_parameter_deserves():
    """engines.batch_estimator with estimator alpha (256 scenarios, D = 2 directions per rollout) on a constructed
    objective: for the linear parameters, whose pathwise derivative is exact and unbiased, α ≈ 1 and the blended
    gradient is as good as the pathwise mean (the zeroth-order variance includes its direction sampling, so it is
    not mistaken for the better estimate); for the jump, whose pathwise derivative is 0, α = 0 and the estimate is
    the smoothed slope; the threshold gets the zeroth-order estimate alone, whatever its pathwise value."""
    tu = tunespec.Tune({"overrides": quiet(1.0), "estimator": "alpha", "batch": 256,
                        "smoothing": {"sigma": 0.3, "directions": 2},
                        "params": {"controller.K2g": {"bounds": [10.0, 100.0]}, "factors.f_0": {"bounds": [6.0, 30.0]},
                                   "controller.K1g[2]": {"bounds": [0.4, 2.5]},
                                   "thresholds.a_ft": {"bounds": [0.2, 0.8]}}})
    value, grad, parts = _constructed(tu)
    estimate = engines.batch_estimator(tu, "loop", grad_one=grad, value_one=value)
    b = jax.tree_util.tree_map(np.asarray, tu.plan().batch(256, 3))  # on the host: a rollout's inputs taken fast
    slopes = [parts(k)[0] for k in np.asarray(b.keys)]
    z_jump = float(tu.z0()["controller.K1g[2]"])
    errors = {"blend": [], "pathwise": []}
    for step in range(3):
        v, terms, g, n_bad, simulated, info = estimate(tu.z0(), b, step)
        assert n_bad == 0 and simulated == 256 * (1 + 2 * 2)
        assert set(info) == {"alpha[controller.K2g]", "alpha[factors.f_0]", "alpha[controller.K1g[2]]"}, \
            "no α for the switch-only threshold"
        for k in ("controller.K2g", "factors.f_0"):
            assert info[f"alpha[{k}]"] > 0.9, (k, info)
            truth, path_mean = SLOPE[k], np.mean([x[k] for x in slopes])
            errors["blend"].append(abs(float(g[k]) - truth))
            errors["pathwise"].append(abs(path_mean - truth))
        smoothed = np.mean([norm.pdf(z_jump - parts(k)[1], scale=0.3) for k in np.asarray(b.keys)])
        assert info["alpha[controller.K1g[2]]"] == 0.0 and abs(float(g["controller.K1g[2]"]) - smoothed) < 0.25, \
            "the slope of the objective smoothed by N(0, σ²): the mean Gaussian density at the rollouts' jumps"
        assert abs(float(g["thresholds.a_ft"]) - SLOPE["thresholds.a_ft"]) < 0.5, "zeroth order, not the made-up 123"
    assert np.median(errors["blend"]) < 1.5 * np.median(errors["pathwise"]) + 0.01, errors


def test_alpha_blend_weighs_by_variance_and_covariance_and_tests_the_paired_difference():
    """engines.alpha_blend on constructed samples: identical estimates → α from the variances; a zeroth-order
    sample that is the pathwise one plus independent noise (positively correlated) → α = 1; a pathwise estimate
    biased by 0.5 against an unbiased zeroth-order one with small paired noise → α = 0."""
    r = np.random.default_rng(0)
    n = 400
    g = r.normal(1.0, 0.1, (n, 1))
    noisy = g + r.normal(0.0, 1.0, (n, 1))
    blend, alpha = engines.alpha_blend(g, noisy)
    assert alpha[0] == pytest.approx(1.0, abs=0.02) and blend[0] == pytest.approx(g.mean(), abs=0.01)
    blend, alpha = engines.alpha_blend(g + 0.5, g + r.normal(0.0, 0.05, (n, 1)))
    assert alpha[0] == 0.0 and blend[0] == pytest.approx(1.0, abs=0.02)
    two = r.normal(0.0, 1.0, (n, 2))
    two -= two.mean(axis=0)  # two independent, agreeing estimates of equal variance: about half each
    _, alpha = engines.alpha_blend(two[:, :1], two[:, 1:])
    assert 0.35 < alpha[0] < 0.65, alpha


def test_every_method_gets_the_gradients_budget():
    """sweeps/tune_gpu.yaml's protocol: the gradient's training rollouts (5 steps × 256 scenarios × (1 + 2 × 2)
    for the α-blend's zeroth-order directions) and each search's, planned without simulating: random and grid
    exactly (the grid's 25 points filled with draws to 25), CMA-ES and CMA-ES with the gradient injected (its
    estimates counted) never more than the gradient's and within one of their generations (rounded to the nearest,
    CMA-ES had 27 candidates, 6,912 rollouts, and the hybrid 7,168 against 6,400)."""
    here = os.path.dirname(os.path.abspath(__file__))
    tu = tunespec.load(os.path.join(here, "..", "sweeps", "tune_gpu.yaml"))
    budget = tu.steps * engines.rollouts_per_estimate(tu, tu.batch)
    assert budget == 5 * 256 * 5
    lam = search.population(tu)
    generation = {"random": tu.batch, "grid": tu.batch, "cmaes": lam * tu.batch,
                  search.HYBRID: lam * tu.batch + engines.rollouts_per_estimate(tu, tu.batch)}
    for m, gen in generation.items():
        n = search.plan_candidates(tu, m, budget)
        cost = n * tu.batch + (n // lam) * engines.rollouts_per_estimate(tu, tu.batch) * (m == search.HYBRID)
        assert cost <= budget and (budget - cost < gen if m in ("cmaes", search.HYBRID) else cost == budget), (m, n, cost)
    path = os.path.join(here, "..", "sweeps", "tune_gpu.yaml")
    raw = yaml.safe_load(open(path))
    tu3 = tunespec.Tune({**raw, "search": {**raw.get("search", {}), "grid": [p.key for p in tu.params][:3]}}, path)
    points = search._grid(tu3, 25)
    assert len(points) == 25 and len({tuple(np.round(u, 9)) for u in points}) == 25, "the grid's 18 points and 7 draws"
    assert search.grid_levels(30, 2) == [6, 5] and search.grid_levels(25, 2) == [5, 5]
    assert search.grid_levels(7, 3) == [2, 2, 1]


def test_cmaes_with_the_gradient_injected_reaches_the_optimum_in_fewer_evaluations(tmp_path):
    """The bowl's three parameters: CMA-ES with three gradient steps injected each generation (pycma's inject,
    Hansen 2011) needs fewer candidate evaluations to come within 1e-3 of the optimum than the same CMA-ES (the
    same library, seed and population) without them, in the median of five seeds."""
    import jax

    def evaluations(method, seed):
        tu, _ = _bowl_problem(tmp_path)
        tu.seed = seed
        z_of = lambda u: {p.key: jnp.log(u[i]) - jnp.log1p(-u[i]) for i, p in enumerate(tu.params)}  # u = σ(z)
        F = lambda u: sum(jnp.log(v / TARGET[k]) ** 2 for k, v in tu.values(z_of(u)).items())
        dF = jax.jit(jax.grad(F))
        prop = search._Proposals(tu, method, 3000, lambda u, g: np.asarray(dF(jnp.asarray(u))))
        for i in range(prop.n):
            u = prop.candidate(i)
            v = float(F(jnp.asarray(u)))
            prop.tell(u, v)
            if v < 1e-3:
                return i + 1
        return prop.n

    hybrid = np.median([evaluations(search.HYBRID, s) for s in range(5)])
    plain = np.median([evaluations("cmaes", s) for s in range(5)])
    assert hybrid < plain, (hybrid, plain)


def test_every_method_ships_the_base_config_when_nothing_beats_it(tmp_path):
    """One rule for the gradient and every search: the shipped candidate is the best on validation among
    everything the method evaluated, the base config included.  On a bowl whose optimum is the base config, no
    search ships a candidate of its own (its best is the base's validation) and the gradient run writes no
    best.yaml; on the bowl of TARGET they ship their own."""
    tu, values = _bowl_problem(tmp_path)
    at_base = lambda z, b: (values(z, b)[0] * 0 + sum(float(np.log(tu.values(z)[k] / tu.values(tu.z0())[k])) ** 2
                                                      for k in TARGET), values(z, b)[1])
    score = lambda z, b: float(np.mean(at_base(z, b)[0]))
    base_val = {**selection.Validator(tu, "loop", at_base)(tu.z0()), "base": True,
                "z": {k: float(v) for k, v in tu.z0().items()}}
    (tmp_path / "flat").mkdir()
    (tmp_path / "bowl").mkdir()
    for m in (*search.METHODS, search.HYBRID):
        r = search.run(tu, m, str(tmp_path / "flat"), budget_rollouts=4 * 30, checkpoints=3, base_validation=base_val,
                       strategy="loop", log=lambda *_: None, score=score, values=at_base,
                       estimator=lambda z, b, step: (0.0, {}, {k: 0.0 for k in z}, 0, 4))
        assert r["best"] is base_val and not selection.shipped(r["best"]), m
        assert len(r["validations"]) == 3
    gt, out = _fake_tune(tmp_path, "g", steps=4)
    res = tune.run(gt, out, log=lambda *_: None, gradient=lambda z, b, step: (*bowl(z, b)[:2], {
        "controller.K2g": jnp.float32(0.0)}, 0, 1), values=lambda z, b: (np.full(b.keys.shape[0], 1.0),
                                                             {k: np.zeros(b.keys.shape[0]) for k in objective.EVENTS}))
    assert res["best"]["step"] == 0 and not selection.shipped(res["best"])
    assert not os.path.exists(os.path.join(out, "best.yaml")), "nothing better than the base: nothing shipped"
    base_bowl = {**selection.Validator(tu, "loop", values)(tu.z0()), "base": True}
    better = search.run(tu, "cmaes", str(tmp_path / "bowl"), budget_rollouts=4 * 30, checkpoints=3,
                        base_validation=base_bowl, strategy="loop", log=lambda *_: None,
                        score=lambda z, b: float(np.mean(values(z, b)[0])), values=values)
    assert selection.shipped(better["best"]) and better["best"]["objective"] < base_bowl["objective"]


def test_the_shipped_variant_is_picked_among_every_method_the_injected_cmaes_included(tmp_path, capsys):
    """scripts/tuned_variant.py picks, on the validation batch, the lowest objective among the methods that ship a
    candidate of their own: here CMA-ES with the gradient injected; the gradient's best is the base config's and
    ships nothing."""
    import importlib.util

    here = os.path.dirname(os.path.abspath(__file__))
    spec = importlib.util.spec_from_file_location("tuned_variant", os.path.join(here, "..", "scripts", "tuned_variant.py"))
    tv = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tv)
    rec = lambda obj, **extra: {"objective": obj, "z": {"controller.K2g": 0.0}, **extra}
    (tmp_path / "result.json").write_text(json.dumps({"best": rec(1.0, base=True, step=0)}))
    for m, obj in (("random", 0.9), ("cmaes", 0.8), (search.HYBRID, 0.6)):
        (tmp_path / f"search-{m}.json").write_text(json.dumps({"result": {"best": rec(obj)}}))
    assert tv.pick(str(tmp_path))[0] == search.HYBRID
    (tmp_path / f"search-{search.HYBRID}.json").write_text(json.dumps({"result": {"best": rec(1.0, base=True)}}))
    assert tv.pick(str(tmp_path))[0] == "cmaes", "a method whose best is the base ships nothing"


def test_the_held_out_table_lets_ship_only_what_survives_the_correction_for_the_methods_compared(tmp_path, capsys):
    """Five methods against the base config on 64 held-out scenarios: a candidate whose uncorrected interval
    excludes zero (p ≈ 0.03) but whose Bonferroni interval at 1 − 0.05/5 does not, and whose Holm p is above 0.05,
    may not ship; one far better may, unless it loses more than 0.05 N of RMS scan-force error.
    scripts/tuned_variant.py writes no config for a refused pick and exits 1."""
    import importlib.util

    rng = np.random.default_rng(3)
    base = rng.normal(2.0, 1.0, 64)
    noise = rng.normal(0.0, 0.5, (5, 64))
    shifts = (-0.15, 0.0, 0.05, -1.0, -1.0)
    events = {k: 0 for k in objective.EVENTS}
    rows = [{"candidate": "base config", "values": base.tolist(), "objective_mean": float(base.mean()),
             "term_force_err": 0.33, **events}]
    for i, (c, sh) in enumerate(zip(("a", "b", "c", "d", "e"), shifts)):
        v = base + sh + noise[i] - noise[i].mean()
        d = paired(base, v)
        rows.append({"candidate": c, "values": v.tolist(), "objective_mean": float(v.mean()), **events,
                     "diff_mean": d["mean"], "diff_ci95": d["ci95"],
                     "p": d["p"], "excludes_zero": d["excludes_zero"], "n": 64,
                     "term_force_err": 0.33 if c != "e" else 0.52})
    assert rows[1]["excludes_zero"] and 0.01 < rows[1]["p"] < 0.05, "the constructed near-miss"
    rows = tune.correct_for_methods(rows)
    a = rows[1]
    assert not a["excludes_zero_corrected"] and a["p_holm"] > 0.05
    assert a["diff_ci_corrected"][0] < a["diff_ci95"][0] and a["diff_ci_corrected"][1] > a["diff_ci95"][1]
    assert selection.held_out_refusals(rows, "a") and not selection.held_out_refusals(rows, "d")
    (why,) = selection.held_out_refusals(rows, "e")
    assert "RMS scan-force error" in why, "2 N √0.52 − 2 N √0.33 = 0.29 N lost"
    # the script: the validation picks "a" (lowest validation objective); the held-out rule refuses it
    here = os.path.dirname(os.path.abspath(__file__))
    spec = importlib.util.spec_from_file_location("tuned_variant", os.path.join(here, "..", "scripts", "tuned_variant.py"))
    tv = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tv)
    spec_path = os.path.join(here, "..", "sweeps", "tune_cpu.yaml")
    z0 = {k: float(v) for k, v in tunespec.load(spec_path).z0().items()}
    rec = lambda obj, **extra: {"objective": obj, "z": z0, "by_event": {}, **extra}
    (tmp_path / "result.json").write_text(json.dumps({"best": rec(1.0, base=True, step=0)}))
    (tmp_path / "search-random.json").write_text(json.dumps({"result": {"best": rec(0.5)}}))
    rows[1]["candidate"] = "random search"
    for r in rows:
        r.pop("p_holm", None)  # written before the correction: the script computes it
    (tmp_path / "evaluation.json").write_text(json.dumps({"rows": rows}))
    out = tmp_path / "tuned.yaml"
    assert tv.main([spec_path, str(tmp_path), "--config", str(out)]) == 1 and not out.exists()
    assert "nothing ships: its objective's difference" in capsys.readouterr().out
    rows[1]["candidate"], rows[4]["candidate"] = "a", "random search"  # now the pick is "d", far better
    (tmp_path / "evaluation.json").write_text(json.dumps({"rows": rows}))
    assert tv.main([spec_path, str(tmp_path), "--config", str(out)]) == 0 and out.exists()
    assert "held-out rule passed" in out.read_text() and "may ship" in capsys.readouterr().out


def test_a_resumed_search_refuses_scores_of_other_candidates(tmp_path):
    """The search's saved scores replay by index only onto the same candidates; the tuning directory's digest
    covers the search and held-out settings, so a changed spec is refused rather than resumed."""
    tu, values = _bowl_problem(tmp_path)
    score = lambda z, b: float(np.mean(values(z, b)[0]))
    base_val = {**selection.Validator(tu, "loop", values)(tu.z0()), "base": True}
    kw = dict(budget_rollouts=4 * 12, checkpoints=2, base_validation=base_val, strategy="loop", log=lambda *_: None,
              score=score, values=values)
    search.run(tu, "random", str(tmp_path), **kw)
    path = tmp_path / "search-random.json"
    saved = json.loads(path.read_text())
    saved["scores"][3]["u"][0] += 0.25
    saved.pop("result")
    path.write_text(json.dumps(saved))
    with pytest.raises(TuneError, match="saved score 3 is of another candidate.*--force"):
        search.run(tu, "random", str(tmp_path), **kw)
    spec = {"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}}}
    digests = {tunespec.Tune({**spec, **extra}).digest() for extra in (
        {}, {"search": {"population": 6}}, {"search": {"hybrid": True}}, {"eval": {"rollouts": 32}})}
    assert len(digests) == 4


def test_diagnosis_tells_a_smooth_term_from_a_jump(tmp_path):
    """Two parameters, two terms: force_err smooth, (a − 1)² + (b − 2)² plus a rollout's own offset, and
    incomplete a jump H(a − s_i) at a rollout's own s_i.  Per interaction set the diagnosis finds the pathwise
    and FD gradients of force_err aligned (cos 1) and the FD consistent with itself; for incomplete the pathwise
    derivative is 0 while the FD sees the jump (no alignment); the tangent's growth is what the tangent says."""
    from hicjax.tuning import diagnose

    tu = tunespec.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]},
                        "factors.f_0": {"bounds": [6.0, 30.0]}}, "weights": {"force_err": 1.0, "incomplete": 1.0}})
    a0, b0 = (float(tu.z0()[k]) for k in ("controller.K2g", "factors.f_0"))
    s_of = lambda key: a0 - 0.2 + 0.4 * (int(np.asarray(key)[-1]) % 97) / 97.0  # each rollout's jump

    def value(z, sc, var, key):
        a, b = float(z["controller.K2g"]), float(z["factors.f_0"])
        terms = {t: 0.0 for t in objective.TERMS}
        terms["force_err"] = (a - 1) ** 2 + (b - 2) ** 2 + int(np.asarray(key)[-1]) % 5
        terms["incomplete"] = float(a > s_of(key))
        return terms["force_err"] + terms["incomplete"], terms

    def jvp(zdz, sc, var, key):
        z, dz = zdz
        v, terms = value(z, sc, var, key)
        da, db = float(dz["controller.K2g"]), float(dz["factors.f_0"])
        dterms = {t: 0.0 for t in objective.TERMS}
        dterms["force_err"] = 2 * (float(z["controller.K2g"]) - 1) * da + 2 * (float(z["factors.f_0"]) - 2) * db
        return v, terms, dterms["force_err"], dterms

    tangent = lambda zdz, sc, var, key: np.array([1.0, 10.0, 1000.0])
    rows, tangents = diagnose.measure(tu, 64, 0.05, "loop", {"scan": (), "push": ("push",)}, log=lambda *_: None,
                                      fns=(jvp, value, tangent))
    table = {(r["interaction"], r["term"]): r for r in diagnose.summary(rows, tangents, tu.weights)}
    for name in ("scan", "push"):
        assert table[(name, "force_err")]["cos_pathwise_fd"] == pytest.approx(1.0, abs=1e-6)
        assert table[(name, "force_err")]["cos_fd_fd"] == pytest.approx(1.0, abs=1e-6)
        assert not table[(name, "incomplete")]["cos_pathwise_fd"] > 0.5, "pathwise 0 against the jump's slope"
        assert table[(name, "objective")]["tangent_growth"] == pytest.approx(1000.0)
    fd_jump = [r["fd_h"] for r in rows if r["term"] == "incomplete" and r["key"] == "controller.K2g"]
    assert min(fd_jump) > 0.5, "the FD sees the jump's density (about 1 / 0.4 per unit of z)"
    some, _ = diagnose.measure(tu, 8, 0.05, "loop", {"scan": ()}, log=lambda *_: None, fns=(jvp, value, tangent),
                               keys=["factors.f_0"])
    assert {r["key"] for r in some} == {"factors.f_0"}, "--params limits the diagnosis to the parameters named"


def test_the_front_of_several_tunings(tmp_path):
    """The Pareto test on hand-made points, and hicjax report on two tuning directories (two weightings): a
    trade-off section whose front leaves out the candidate with more force-limit crossings than its base."""
    from hicjax.study import plots
    from hicjax import report

    pts = np.array([[1.0, 5.0], [2.0, 2.0], [3.0, 1.0], [2.5, 2.5], [1.0, 6.0]])
    np.testing.assert_array_equal(plots.pareto(pts), [True, True, True, False, False])
    ev0 = {k: 0 for k in objective.EVENTS}
    dirs = []
    for name, cands in (("quality", (("base config", 0.2, 0.3, 0), ("cmaes search", 0.1, 0.4, 0))),
                        ("comfort", (("base config", 0.2, 0.3, 0), ("cmaes search", 0.3, 0.1, 3)))):
        d = tmp_path / name
        d.mkdir()
        rows = [{"candidate": c, "objective_mean": 1.0, "objective_ci95": [0.9, 1.1], "diff_mean": 0.0,
                 "diff_ci95": [-0.1, 0.1], "d_z": 0.0, "p": 1.0, "excludes_zero": False, "n": 8, "nonfinite": 0,
                 **ev0, "ev_force": ev, "term_force_err": f, "term_guiding_effort": g, "term_null_leakage": 0.2}
                for c, f, g, ev in cands]
        (d / "evaluation.json").write_text(json.dumps({"rows": rows, "curves": {"gradient": [[0, 1.0]]},
                                           "half_gain": {}, "wall_s": {}, "eval_rollouts": 8, "budget_env_steps": 1}))
        dirs.append(str(d))
    text = report.report(dirs, str(tmp_path / "docs"))
    assert "### The trade-off front" in text and os.path.getsize(tmp_path / "docs" / "front.png") > 0


def test_replicates_of_a_contest_share_the_held_out_scenarios_and_claim_only_the_orders_they_agree_on(tmp_path):
    """--replicate k: training and validation streams moved by k × REPLICATE_STRIDE, the held-out seed kept;
    hicjax report on three replicates of one problem gives their table and claims an order of two methods only
    where every replicate has it (here grid < random in all three; gradient and random swap in the third)."""
    from hicjax import report

    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "sweeps", "tune_cpu.yaml")
    r0, r2 = tunespec.load(path), tunespec.load(path, replicate=2)
    assert r2.seed == r0.seed + 2 * tunespec.REPLICATE_STRIDE
    assert r2.val_seed == r0.val_seed + 2 * tunespec.REPLICATE_STRIDE and r2.eval_seed == r0.eval_seed
    assert r2.digest() != r0.digest(), "a replicate is another tuning directory"
    dirs = []
    for k, (grad, rand, grid) in enumerate(((1.1, 1.2, 1.0), (1.0, 1.3, 1.05), (1.25, 1.2, 1.1))):
        d = tmp_path / f"tune-r{k}"
        d.mkdir()
        tu = tunespec.load(path, replicate=k)
        (d / "spec.yaml").write_text(yaml.safe_dump({"digest": tu.digest(), **tu.resolved}, sort_keys=False))
        rows = [{"candidate": c, "objective_mean": m, "objective_ci95": [m - 0.1, m + 0.1], "diff_mean": m - 1.5,
                 "diff_ci95": [m - 1.6, m - 1.4], "d_z": 1.0, "p": 0.001, "excludes_zero": c != "base config",
                 "n": 64, "nonfinite": 0, **{e: 0 for e in objective.EVENTS}, "term_force_err": 0.3}
                for c, m in (("base config", 1.5), ("gradient (alpha)", grad), ("random search", rand),
                             ("grid search", grid))]
        (d / "evaluation.json").write_text(json.dumps({"rows": rows, "curves": {"gradient": [[0, 1.5]]},
                                           "half_gain": {}, "wall_s": {}, "eval_rollouts": 64, "budget_env_steps": 1}))
        dirs.append(str(d))
    text = report.report(dirs, str(tmp_path / "docs"))
    assert "### Replicates of one contest" in text and "### The trade-off front" not in text
    agreed = text.split("replicates: ")[1].split(".\n")[0].split(", ")
    assert "grid search < random search" in agreed and "gradient (alpha) < random search" not in agreed
    assert "random search < gradient (alpha)" not in agreed
    assert "| random search | **-0.3 [" in text, "the corrected difference, bold where it excludes zero"
