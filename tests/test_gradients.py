"""Gradients through whole rollouts, in float64: both tuning engines against central finite differences
across the contact onset, and a tuning problem with a known optimum.

One objective serves the module (one compile per engine): a quiet scan whose recovery reaches the neck at
t ≈ 0.2 s; the contact force rises from 0 to ~10 N and settles; the objective is the squared error of the
scanning force to 11 N in the windows after ``SETTLE`` [s], on a path designed for 10 N at the base gains
(the path is fixed while tuning), and the parameter is the scale s of the main-task stiffness K1g.  The
steady force f then solves f = (1 − a_f(f)) s K1z (δ − f/k_neck), so the optimum is known in closed form.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hicjax import dynamics, factors, rollout, scenario, tune
from hicjax.scene import load_scene

EVENTS = ("push", "sway", "lean", "turn", "sneeze", "grasp", "approach", "contact")
DURATION, SETTLE, TARGET = 1.0, 0.7, 11.0  # [s], [s], [N]


def spec(**extra):
    return {"overrides": {"scenario.duration": DURATION, "scenario.known_at": [0.02, 0.02],
                          "scenario.randomize_model": False, "modes.T_rec": 0.3, "run.stride": 5,
                          **{f"scenario.{e}.prob": 0.0 for e in EVENTS}},
            "params": {"controller.K1g": {"bounds": [0.25, 4.0]}}, "weights": {"force_err": 1.0},
            "target_force": TARGET, "settle": SETTLE, **extra}


@pytest.fixture(scope="module")
def x64():
    with jax.enable_x64(True):
        yield


@pytest.fixture(scope="module")
def problem(x64):
    tu = tune.Tune(spec())
    item = rollout.take(rollout.make_batch(tu.base_cfg, scenario.geometry(load_scene()), 1, tu.seed), 0)
    return tu, item


def test_engines_match_finite_differences_across_the_contact_onset(problem):
    """Forward (jvp) and reverse (checkpointed scan) against float64 central FD, h = 1e-6 in z.
    Tolerances: the engines agree to 1e-6 relative; FD to 1e-4 relative (its truncation error is
    O(h²) ≈ 1e-12; measured agreement ~1e-7)."""
    tu, item = problem
    z = tu.z0()
    assert z["controller.K1g"].dtype == jnp.float64
    grad_f, jvp = tune.gradient_fn(tu, "forward", "loop")
    v_f, _, g_f = grad_f(z, *item)
    v_r, _, g_r = tune.gradient_fn(tu, "reverse", "loop")[0](z, *item)
    zero = {"controller.K1g": jnp.float64(0.0)}
    h = 1e-6
    at = lambda dz: float(jvp({"controller.K1g": z["controller.K1g"] + dz}, zero, *item)[0])
    fd = (at(h) - at(-h)) / (2 * h)
    g_f, g_r = float(g_f["controller.K1g"]), float(g_r["controller.K1g"])
    print(f"objective {float(v_f):.6g} N²; d/dz: forward {g_f:.9g}, reverse {g_r:.9g}, FD {fd:.9g}")
    assert float(v_f) == pytest.approx(float(v_r), rel=1e-12)
    assert abs(g_f) > 1.0, "the objective must depend on the stiffness"
    assert g_r == pytest.approx(g_f, rel=1e-6)
    assert fd == pytest.approx(g_f, rel=1e-4)
    # the differentiated horizon crosses the contact onset: the probe starts above the neck, free of contact,
    # and ends pressing on it at ~10 N (an objective of ≈ (11 − 10)² N²)
    scene = load_scene()
    geo = scenario.geometry(scene)
    tcp0 = dynamics.kinematics(scene, jnp.asarray(scene.q_home)).p
    assert float(tcp0[2]) - (geo.patient_p[2] + geo.neck_radius) > 0.03
    assert 0.3 < float(v_f) < 3.0

def test_tuning_reaches_the_known_optimum(problem, tmp_path):
    """s* = f / ((1 − a_f(f)) K1z (δ − f/k_neck)) at f = 11 N; tuning from s = 1 (10 N) gets within 5 % of it
    (the formula leaves out the 0.2 mm contact penetration, which alone moves s* up by ~2-4 %) and the
    steady force to within 0.2 N of the target (objective < 0.04 N², from > 1 N² at s = 1)."""
    tu0, item = problem
    tu = tune.Tune(spec(steps=14, batch=1, lr=0.2, clip=10.0, checkpoint_every=14))
    assert tu.loss_digest() == tu0.loss_digest(), "same objective: the engines compiled above are reused"
    cfg = tu.base_cfg
    fp = factors.FactorParams(p=jnp.float64(cfg.factors.p), r_h=0.0, r_b=0.0, r_p=0.0, x_top=0.0, x_bottom=0.0,
                              f_0=jnp.float64(cfg.factors.f_0), tau_0=0.0)
    a_f = float(factors.a_f(jnp.float64(TARGET), fp))
    k_neck = scenario.geometry(load_scene()).neck_k
    s_star = TARGET / ((1.0 - a_f) * cfg.controller.K1g[2] * (cfg.scenario.path_depth - TARGET / k_neck))
    res = tune.run(tu, str(tmp_path / "tune"), log=lambda *_: None)
    s = res["final"]["controller.K1g"]
    print(f"s* = {s_star:.4f} (closed form), tuned s = {s:.4f}; objective {res['history'][0]['objective']:.4g} → "
          f"{res['history'][-1]['objective']:.4g} N²")
    assert res["status"] == "done"
    assert s_star > 1.2, "the problem must ask for a real change"
    assert s == pytest.approx(s_star, rel=0.05)
    assert res["history"][-1]["objective"] < 0.04 and res["history"][0]["objective"] > 1.0
