"""The GPU tuning protocol of sweeps/tune_gpu.yaml at a size the CPU finishes in a few minutes, with real
rollouts: every search method including CMA-ES with the gradient steps injected, at the gradient's training
budget, then the held-out paired evaluation of every method's shipped candidate.  The gradient is the
zeroth-order estimate here (one compiled program: a forward-mode one would double the module's compile time); the
α-blend's own code path runs on a constructed objective in tests/test_tune.py and the pathwise engines against
finite differences in tests/test_gradients.py.  Then the contest (hicjax contest) on the same problem from a
mistuned start, end to end: its value program is this module's, its forward-mode one the only other compile."""

import csv
import json
import os

import numpy as np
import pytest

from hicjax.core.config import EVENTS
import yaml

from hicjax.tuning import contest, search, tune, tunespec

# 1 s rollouts that scan from ≈ 0.3 s: recovery as one min-jerk of 0.3 s (its landing descent alone takes ≥ 0.9 s)
TINY = {"overrides": {"scenario.duration": 1.0, "scenario.known_at": [0.02, 0.02], "scenario.randomize_model": False,
                      "modes.T_rec": 0.3, "modes.approach_speed": 0.0, "run.stride": 5,
                      **{f"scenario.{e}.prob": 0.0 for e in EVENTS}},
        "params": {"controller.K1g[2]": {"bounds": [0.4, 2.5]}, "thresholds.a_ft": {"bounds": [0.2, 0.8]}},
        "weights": {"force_err": 1.0, "incomplete": 1.0}, "target_force": 11.0, "settle": 0.7,
        "estimator": "zeroth", "smoothing": {"sigma": 0.3, "directions": 1}, "steps": 2, "batch": 1, "lr": 0.1,
        "validation": {"rollouts": 1, "every": 1}, "eval": {"rollouts": 2},
        "search": {"grid": ["controller.K1g[2]"], "population": 4, "hybrid": True}}


@pytest.fixture(scope="module")
def protocol(tmp_path_factory):
    tu = tunespec.Tune(TINY)
    out = str(tmp_path_factory.mktemp("protocol") / "tune")
    return tu, out, tune.tune_and_compare(tu, out, strategy="loop", log=lambda *_: None)


def test_the_protocol_end_to_end_with_the_remedies(protocol):
    """Every step has a finite gradient; every method, the hybrid included, has validated candidates and the
    gradient's training env-steps to within one of its generations (the hybrid's count its gradient's rollouts),
    as evaluation.json reports them; the held-out table has every method's row, the ones that ship nothing at the
    base's numbers."""
    tu, out, res = protocol
    history = list(csv.DictReader(open(os.path.join(out, "history.csv"))))
    assert len(history) == 2
    for r in history:
        assert int(r["bad_rollouts"]) == 0 and np.isfinite(float(r["grad_norm"])) and float(r["grad_norm"]) > 0
    assert set(res["searches"]) == {*search.METHODS, search.HYBRID}
    steps = tu.rollout_steps()
    budget = res["result"]["env_steps"]
    assert budget == 2 * 1 * (1 + 2 * 1) * steps
    lam = search.population(tu)
    evaluation = json.load(open(os.path.join(out, "evaluation.json")))
    generation = {"random": 1, "grid": 1, "cmaes": lam, search.HYBRID: lam + 3}  # rollouts of one generation
    for m, s in res["searches"].items():
        assert s["validations"] and abs(s["env_steps"] - budget) <= generation[m] * steps, (m, s["env_steps"], budget)
        assert evaluation["train_env_steps"][m] == s["env_steps"]
    hybrid = res["searches"][search.HYBRID]
    assert hybrid["env_steps"] > hybrid["candidates"] * tu.batch * steps, "the injected gradients' rollouts count"
    rows = evaluation["rows"]
    assert [r["candidate"] for r in rows][0] == "base config" and len(rows) == 6
    assert all(r["n"] == 2 for r in rows)
    for r in rows[1:]:
        assert r["train_env_steps"] > 0 and (r["shipped"] or r["diff_mean"] == 0.0)
    vs = {v["candidate"]: v for v in evaluation["versus_gradient"]}
    assert set(vs) == {r["candidate"] for r in rows} - {rows[1]["candidate"]}, "every other row against the gradient"
    g = np.asarray(rows[1]["values"], float)
    for r in rows[2:]:
        assert vs[r["candidate"]]["diff_mean"] == pytest.approx(float(np.mean(np.asarray(r["values"], float) - g)),
                                                                 abs=1e-9)
    assert f"− {rows[1]['candidate']}, paired" in open(os.path.join(out, "evaluation.md")).read()
    assert os.path.getsize(os.path.join(out, "evaluation.png")) > 0


# the same problem from a stiffness 2.2 × the default (far too stiff for 11 N), 2 seeds, 1 scenario per evaluation;
# B = 12 rollouts: random 12 candidates, CMA-ES 2 generations of λ = 6 (d = 2), the gradient 2 steps of 3 rollouts
CONTEST = {**TINY, "params": {**TINY["params"], "controller.K1g[2]": {"bounds": [0.4, 2.5], "init": 2.2}},
           "eval": {"rollouts": 2, "seed": 1000},
           "contest": {"budget": 12 * 1000, "seeds": 2, "methods": ["pathwise", "random", "cmaes"],
                       "gate": {"draws": 3, "rollouts": 2, "ratio": 1.0}, "curve": {"rollouts": 1},
                       "target": {"rollouts": 1}}}


def test_the_contest_end_to_end_on_the_simulator(tmp_path, protocol):
    """Gate, every method × 2 seeds batched, budgets, the three sets, the tables and the figure, with real
    rollouts; the compiled value program is the protocol's (same objective: tunespec.loss_digest)."""
    path = tmp_path / "contest.yaml"
    path.write_text(yaml.safe_dump(CONTEST))
    c = contest.Contest(str(path))
    assert c.tu.loss_digest() == protocol[0].loss_digest()
    assert c.grad_steps == {"pathwise": 2} and c.candidates == {"random": 12, "cmaes": 12}
    r = contest.run(c, str(tmp_path / "c"), strategy="loop", log=lambda *_: None)
    gate, res = r["gate"], r["result"]
    assert gate["passed"] and len(gate["rows"]) == 3, "from 2.2 × the stiffness some draw must gain"
    assert res is not None
    for m, spent in res["env_steps"].items():
        assert 0 < max(spent) <= res["budgets"][m], m
    assert [len(s) for s in res["curves"]["pathwise"]] == [2, 2], "B/4 and B/2"
    assert [len(s) for s in res["curves"]["cmaes"]] == [4, 4], "B/4 … B"
    assert all(np.isfinite(p["objective"]) for s in res["curves"].values() for seed in s for p in seed)
    assert len(res["comparisons"]) == 1 and res["comparisons"][0]["n"] == 2
    for name in ("gate.md", "contest.md", "curves.png", "contest.json", "state.json"):
        assert os.path.getsize(tmp_path / "c" / name) > 0
    assert "pathwise − " in (tmp_path / "c" / "contest.md").read_text()
