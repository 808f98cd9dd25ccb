"""The tuning contest (hicjax.tuning.contest) on a constructed objective: its spec's errors before any compile, the
seeds' gradients batched in one call equal to each seed's alone, an interrupted contest resuming to the same
answer within every budget, the gate failing at the optimum (the whole protocol on the simulator:
tests/test_protocol.py)."""

import json
import os

import jax
import numpy as np
import pytest
import yaml

from hicjax.core.config import EVENTS
from hicjax.tuning import contest, engines, objective, tunespec
from hicjax.tuning.tunespec import TuneError

OPT = {"controller.K2g": 0.7, "factors.f_0": -0.4}  # the constructed objective's optimum in z


def value_one(z, sc, var, key):
    """A constructed rollout: a bowl in z plus scenario noise that grows with z (so paired differences spread)."""
    noise = 0.05 * float(np.asarray(jax.random.normal(key, ())))
    v = sum((float(z[k]) - o) ** 2 for k, o in OPT.items()) + 0.3 + noise * (1.0 + float(z["controller.K2g"]) ** 2)
    return v, {e: 0.0 for e in objective.EVENTS}


def grad_one(z, sc, var, key, names=None):
    v, aux = value_one(z, sc, var, key)
    return v, aux, {k: 2.0 * (float(z[k]) - o) for k, o in OPT.items() if names is None or k in names}


def quiet(duration):
    return {"scenario.duration": duration, "scenario.known_at": [0.02, 0.02], "scenario.randomize_model": False,
            **{f"scenario.{e}.prob": 0.0 for e in EVENTS}}


def constructed_spec(**contest_changes):
    return {"overrides": quiet(0.05), "params": {"controller.K2g": {"bounds": [10.0, 200.0], "init": 150.0},
                                                  "factors.f_0": {"bounds": [6.0, 30.0], "init": 25.0}},
            "batch": 2, "lr": 0.3, "smoothing": {"sigma": 0.3, "directions": 1}, "eval": {"rollouts": 8, "seed": 1000},
            "contest": {"budget": 3600, "seeds": 2, "gate": {"draws": 8, "rollouts": 6}, "curve": {"rollouts": 6},
                        "target": {"rollouts": 6}, **contest_changes}}


def write(tmp_path, spec, name="p"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return str(path)


def test_a_contest_spec_is_refused_before_any_compile_with_the_key_named(tmp_path):
    base = constructed_spec()
    bad = {"seeds": ({"seeds": 1}, "contest.seeds: a contest compares methods over seeds and needs at least 2"),
           "share": ({"gradient_share": 0.0}, "contest.gradient_share: must be > 0"),
           "share_neg": ({"gradient_share": -0.5}, "contest.gradient_share: must be > 0"),
           "share_big": ({"gradient_share": 1.5}, "contest.gradient_share: must be <= 1"),
           "key": ({"seed": 3}, "contest: unknown key 'seed'; did you mean seeds"),
           "method": ({"methods": ["pathwise", "cma"]}, "unknown method 'cma'; did you mean cmaes"),
           "no_bb": ({"methods": ["pathwise", "alpha"]}, "needs a gradient method"),
           "small": ({"budget": 100}, "pays for"),
           "overlap": ({"curve": {"seed": 1000}}, "eval.seed and curve.seed are both 1000"),
           "train": ({"target": {"seed": 10000}}, "target.seed 10000 is a training seed")}
    for name, (change, message) in bad.items():
        with pytest.raises(TuneError, match=message):
            contest.Contest(write(tmp_path, {**base, "contest": {**base["contest"], **change}}, name))
    out_of_box = {**base, "params": {**base["params"], "controller.K2g": {"bounds": [10.0, 200.0], "init": 250.0}}}
    with pytest.raises(TuneError, match=r"params.controller.K2g: the initial value 250.0 must lie strictly inside"):
        contest.Contest(write(tmp_path, out_of_box, "init"))
    with pytest.raises(TuneError, match="needs a 'contest' section"):
        contest.Contest(write(tmp_path, {k: v for k, v in base.items() if k != "contest"}, "none"))
    with pytest.raises(TuneError, match=r"the gate's size: expected DRAWS SCENARIOS, each at least 2, got \[16, 1\]"):
        contest.Contest(write(tmp_path, base, "gate"), gate_size=(16, 1))
    sized = contest.Contest(write(tmp_path, base, "gate"), gate_size=(16, 32))  # a gate sized for a CPU
    assert (sized.gate["draws"], sized.gate["rollouts"]) == (16, 32) and sized.resolved()["gate"]["rollouts"] == 32
    here = os.path.dirname(os.path.abspath(__file__))
    for name in ("tune.yaml", "tune_mistuned.yaml", "tune_stiff_neck.yaml", "tune_press15.yaml", "tune_quiet.yaml"):
        contest.Contest(os.path.join(here, "..", "sweeps", name))  # the shipped problems load


@pytest.mark.parametrize("estimator", ["mixed", "alpha"])
def test_the_seeds_gradients_in_one_call_equal_each_seed_alone(tmp_path, estimator):
    """engines.grouped_estimator over three seeds, each its own parameters and batch, in one call: each seed's
    objective and gradient are those of batch_estimator on that seed's batch alone (the zeroth-order
    directions differ, one draw per rollout row, so under alpha the pathwise part is compared); the grouped rows
    hold float32 parameters, hence 1e-6."""
    c = contest.Contest(write(tmp_path, constructed_spec()))
    tu = tunespec.load(c.path, estimator=estimator)
    pl = tu.plan()
    grouped = engines.grouped_estimator(tu, "loop", grad_one=grad_one, value_one=value_one)
    alone = engines.batch_estimator(tu, "loop", grad_one=grad_one, value_one=value_one)
    zs = [{"controller.K2g": 0.1 * k, "factors.f_0": -0.2 * k} for k in range(3)]
    bs = [pl.batch(3, 100 + k) for k in range(3)]
    for k, (v, terms, g, n_bad, simulated, info) in enumerate(grouped(zs, bs, 0)):
        v1, _, g1, _, sim1, _ = alone(zs[k], bs[k], 0)
        assert v == pytest.approx(v1, rel=1e-6) and simulated == sim1 == 3 * (1 + 2 * (estimator == "alpha"))
        if estimator == "mixed":
            for key in OPT:
                assert float(g[key]) == pytest.approx(float(g1[key]), rel=1e-6, abs=1e-6)
                assert float(g[key]) == pytest.approx(2.0 * (zs[k][key] - OPT[key]), rel=1e-6, abs=1e-6)
        else:
            assert set(info) == {f"alpha[{key}]" for key in OPT}


def test_an_interrupted_contest_resumes_to_the_same_answer_within_every_budget(tmp_path):
    spec = write(tmp_path, constructed_spec())
    whole = contest.run(contest.Contest(spec), str(tmp_path / "whole"), strategy="loop", value_one=value_one,
                        grad_one=grad_one, log=lambda *_: None)["result"]
    calls = {"n": 0}

    def flaky(z, sc, var, key):
        calls["n"] += 1
        if calls["n"] == 230:  # in the black-box phase's second round (66 gate, 48 alpha, 72 a round)
            raise KeyboardInterrupt
        return value_one(z, sc, var, key)

    c = contest.Contest(spec)
    with pytest.raises(KeyboardInterrupt):
        contest.run(c, str(tmp_path / "cut"), strategy="loop", value_one=flaky, grad_one=grad_one,
                    log=lambda *_: None)
    state = json.load(open(tmp_path / "cut" / "state.json"))
    assert state["grad"] and 0 < len(state["bb"]["random/0"]["scores"]) < c.candidates["random"]
    resumed = contest.run(c, str(tmp_path / "cut"), strategy="loop", value_one=value_one, grad_one=grad_one,
                          log=lambda *_: None)["result"]
    for key in ("curves", "target_T", "reach_T", "held_out_mean", "env_steps"):
        assert json.dumps(resumed[key]) == json.dumps(whole[key]), key
    for m, spent in whole["env_steps"].items():  # every method-seed within its budget, the gradient's half of B
        assert max(spent) <= whole["budgets"][m] and whole["budgets"][m] == 3600 * (0.5 if m in contest.GRADIENT
                                                                                    else 1.0)
        assert min(spent) > 0.75 * whole["budgets"][m], f"{m} left most of its budget unused"
    assert whole["held_out_mean"]["pathwise"] < 0.5 * whole["held_out_start"]  # the bowl's optimum is found


def test_the_gate_fails_where_the_start_is_already_the_optimum(tmp_path):
    """The null control: from the bowl's optimum no draw gains beyond the noise, so the gate fails and the contest
    does not run."""
    at_opt = constructed_spec()
    lo, hi = 10.0, 200.0  # K2g's box (log scale): z = 0.7 at the value below
    u = float(1.0 / (1.0 + np.exp(-0.7)))
    f0_u = float(1.0 / (1.0 + np.exp(0.4)))
    at_opt["params"] = {"controller.K2g": {"bounds": [lo, hi], "init": float(np.exp(np.log(lo) + u * np.log(hi / lo)))},
                        "factors.f_0": {"bounds": [6.0, 30.0], "init": 6.0 + 24.0 * f0_u}}
    r = contest.run(contest.Contest(write(tmp_path, at_opt)), str(tmp_path / "null"), strategy="loop",
                    value_one=value_one, grad_one=grad_one, log=lambda *_: None)
    assert r["result"] is None and not r["gate"]["passed"] and r["gate"]["best"]["half_widths"] < 5.0
    assert not os.path.exists(tmp_path / "null" / "contest.json")
    assert "fails" in (tmp_path / "null" / "gate.md").read_text()


def test_the_summary_tells_a_gate_passed_without_its_contest_from_a_failed_one(tmp_path):
    """``hicjax contest --gate-only``: a problem whose gate passes but whose contest was not run is not called failed."""
    gated = contest.run(contest.Contest(write(tmp_path, constructed_spec())), str(tmp_path / "g"), strategy="loop",
                        value_one=value_one, gate_only=True, log=lambda *_: None)
    assert gated["gate"]["passed"] and gated["result"] is None
    failed = {"problem": "null", "result": None, "gate": {**gated["gate"], "passed": False}}
    rows, text = contest.summarize([gated, failed])
    assert not rows
    lines = text.splitlines()
    assert "| p | passes, contest not run (" in lines[2] and "| null | fails (" in lines[3]
