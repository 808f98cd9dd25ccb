"""Tuning: spec errors, parameter transforms, resume and divergence of the optimizer loop, the baselines on a
constructed problem, the held-out evaluation's pairing (the engines against float64 finite differences and a
problem with a known optimum are in test_gradients.py)."""

import csv
import json
import os

import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from hicjax import engines, objective, search, selection, tune, tunespec
from hicjax.config import EVENTS, ConfigError
from hicjax.tunespec import TuneError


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
    with pytest.raises(ConfigError, match="search.grid"):
        tunespec.Tune({**base, "search": {"grid": ["factors.p"]}})
    with pytest.raises(ConfigError, match="steps: must be >= 1"):
        tunespec.Tune({**base, "steps": 0})
    with pytest.raises(ConfigError, match="does not exist"):
        tunespec.load(str(tmp_path / "none.yaml"))
    bad = tmp_path / "exp.yaml"
    bad.write_text("params: {controller.K2g: {bounds: [10.0, 100.0]}}\nweights: {null_leakage: 1.0e5}\n")
    with pytest.raises(ConfigError, match=r"write 1.0e\+5"):  # YAML 1.1 reads 1.0e5 as a string
        tunespec.load(str(bad))
    here = os.path.dirname(os.path.abspath(__file__))
    for name in ("tune.yaml", "tune_cpu.yaml"):  # the shipped specs load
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
    parts = tunespec.Tune({"overrides": quiet(1.0), "params": {"controller.K1g[0:2]": {"bounds": [0.5, 2.0]},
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
        out[m] = search.run(tu, m, str(tmp_path), budget_rollouts=4 * 60, checkpoints=5, base_validation=base_val,
                            strategy="loop", log=lambda *_: None, score=score, values=values)
    gain = lambda r: base_val["objective"] - r["best"]["objective"]
    offset = base_val["objective"] - sum(np.log(tu.values(tu.z0())[k] / t) ** 2 for k, t in TARGET.items())
    assert out["cmaes"]["candidates"] >= 50 and len(out["cmaes"]["validations"]) == 5
    assert out["cmaes"]["best"]["objective"] - offset < 0.02, "CMA-ES reaches the optimum"
    found = out["cmaes"]["best"]["values"]
    assert all(abs(np.log(found[k] / t)) < 0.1 for k, t in TARGET.items())
    assert gain(out["random"]) > 0 and gain(out["grid"]) > 0
    # resuming replays the saved scores: nothing is simulated again and the result is the same
    again = search.run(tu, "cmaes", str(tmp_path), budget_rollouts=4 * 60, checkpoints=5, base_validation=base_val,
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
    from hicjax.scenario import Batch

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


def test_alpha_blend_picks_the_estimator_the_objective_deserves():
    """A step objective F_i(x) = H(x − s_i) (s_i spread about x): the pathwise derivative is exactly 0 per
    rollout and the smoothed one is the density of the jump, so the two disagree and α = 0 (zeroth order).  A
    smooth one F_i(x) = (x − c_i)²: both are unbiased, the pathwise samples vary less, and α > 1/2 (α = 1 when
    the rollouts agree exactly); the blend is then within the pathwise mean's error of the true gradient."""
    r = np.random.default_rng(3)
    n, x, sigma, D = 256, 0.0, 0.3, 8
    u = r.standard_normal((n, D))
    s = r.uniform(-0.5, 0.5, n)
    step = lambda x_, s_: (x_ > s_).astype(float)
    g_zero_step = np.mean((step(x + sigma * u, s[:, None]) - step(x - sigma * u, s[:, None])) * u, axis=1) / (2 * sigma)
    g, alpha = engines.alpha_blend(np.zeros((n, 1)), g_zero_step[:, None])
    assert alpha[0] == 0.0 and g[0] == pytest.approx(g_zero_step.mean()) and g[0] > 0.3
    c = r.normal(0.0, 0.1, n)
    quad = lambda x_, c_: (x_ - c_) ** 2
    g_path = 2 * (x - c)
    g_zero = np.mean((quad(x + sigma * u, c[:, None]) - quad(x - sigma * u, c[:, None])) * u, axis=1) / (2 * sigma)
    g, alpha = engines.alpha_blend(g_path[:, None], g_zero[:, None])
    assert alpha[0] > 0.5 and abs(g[0] - 2 * (x - c.mean())) < 3 * g_path.std() / np.sqrt(n)
    _, alpha = engines.alpha_blend(np.full((n, 1), 0.4), g_zero[:, None] * 0 + 0.4 + 0.01 * u[:, :1])
    assert alpha[0] == 1.0


def test_cmaes_with_the_gradient_injected_reaches_the_optimum_in_fewer_evaluations(tmp_path):
    """The bowl's three parameters: CMA-ES with three gradient steps injected each generation (pycma's inject,
    Hansen 2011) needs fewer candidate evaluations to come within 1e-3 of the optimum than the same pycma
    CMA-ES without them and than the cmaes package's, in the median of five seeds (measured 63, 133, 106)."""
    import jax

    def evaluations(method, seed, with_gradient):
        tu, _ = _bowl_problem(tmp_path)
        tu.seed = seed
        z_of = lambda u: {p.key: jnp.log(u[i]) - jnp.log1p(-u[i]) for i, p in enumerate(tu.params)}  # u = σ(z)
        F = lambda u: sum(jnp.log(v / TARGET[k]) ** 2 for k, v in tu.values(z_of(u)).items())
        dF = jax.jit(jax.grad(F))
        prop = search._Proposals(tu, method, 3000, (lambda u, g: np.asarray(dF(jnp.asarray(u)))) if with_gradient
                                 else None)
        for i in range(prop.n):
            u = prop.candidate(i)
            v = float(F(jnp.asarray(u)))
            prop.tell(u, v)
            if v < 1e-3:
                return i + 1
        return prop.n

    hybrid = np.median([evaluations(search.HYBRID, s, True) for s in range(5)])
    plain = np.median([evaluations(search.HYBRID, s, False) for s in range(5)])
    cmaes = np.median([evaluations("cmaes", s, False) for s in range(5)])
    assert hybrid < plain and hybrid < cmaes, (hybrid, plain, cmaes)


def test_diagnosis_tells_a_smooth_term_from_a_jump(tmp_path):
    """Two parameters, two terms: force_err smooth, (a − 1)² + (b − 2)² plus a rollout's own offset, and
    incomplete a jump H(a − s_i) at a rollout's own s_i.  Per interaction set the diagnosis finds the pathwise
    and FD gradients of force_err aligned (cos 1) and the FD consistent with itself; for incomplete the pathwise
    derivative is 0 while the FD sees the jump (no alignment); the tangent's growth is what the tangent says."""
    from hicjax import diagnose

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


def test_the_front_of_several_tunings(tmp_path):
    """The Pareto test on hand-made points, and hicjax report on two tuning directories (two weightings): a
    trade-off section whose front leaves out the candidate with more force-limit crossings than its base."""
    from hicjax import plots, report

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
