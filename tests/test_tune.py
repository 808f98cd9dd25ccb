"""Tuning: spec errors, both gradient engines against float64 central finite differences across a contact
change (and against each other), a tuning problem with a known optimum, resume and divergence."""

import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hicjax import config, rollout, scenario, tune
from hicjax.config import ConfigError
from hicjax.scene import load_scene

EVENTS = ("push", "sway", "lean", "turn", "sneeze", "grasp", "approach", "contact")


def quiet(duration, **extra):
    return {"scenario.duration": duration, "scenario.known_at": [0.02, 0.02], "scenario.randomize_model": False,
            **{f"scenario.{e}.prob": 0.0 for e in EVENTS}, **extra}


def test_spec_errors(tmp_path):
    base = {"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}}}
    with pytest.raises(ConfigError, match="did you mean params"):
        tune.Tune({**base, "param": {}})
    with pytest.raises(ConfigError, match="did you mean controller.K2g"):
        tune.Tune({**base, "params": {"controller.K2": {"bounds": [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match="only continuous traced fields"):
        tune.Tune({**base, "params": {"controller.damping": {"bounds": [0.0, 1.0]}}})
    with pytest.raises(ConfigError, match="only continuous traced fields"):
        tune.Tune({**base, "params": {"scenario.duration": {"bounds": [1.0, 2.0]}}})
    with pytest.raises(ConfigError, match="low < high"):
        tune.Tune({**base, "params": {"controller.K2g": {"bounds": [100.0, 10.0]}}})
    with pytest.raises(ConfigError, match="strictly inside the bounds"):
        tune.Tune({**base, "params": {"controller.K2g": {"bounds": [60.0, 100.0]}}})
    with pytest.raises(ConfigError, match="log scale needs low > 0"):
        tune.Tune({**base, "params": {"factors.x_top": {"bounds": [-0.1, 0.2], "scale": "log"}}})
    with pytest.raises(ConfigError, match="did you mean force_err"):
        tune.Tune({**base, "weights": {"force_error": 1.0}})
    with pytest.raises(ConfigError, match="held-out"):
        tune.Tune({**base, "seed": 3, "eval": {"seed": 3}})
    with pytest.raises(ConfigError, match="steps: must be >= 1"):
        tune.Tune({**base, "steps": 0})
    with pytest.raises(ConfigError, match="does not exist"):
        tune.load(str(tmp_path / "none.yaml"))


def test_parameter_transforms_stay_in_bounds():
    tu = tune.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]},
                                                       "factors.p": {"bounds": [2.0, 12.0], "scale": "linear"},
                                                       "controller.K1g": {"bounds": [0.5, 2.0]}}})
    z0 = tu.z0()
    v0 = tu.values(z0)
    assert abs(float(v0["controller.K2g"]) - 50.0) < 1e-3 and abs(float(v0["factors.p"]) - 6.0) < 1e-4
    assert abs(float(v0["controller.K1g"]) - 1.0) < 1e-5, "a vector field is tuned as a scale, starting at 1"
    for big in (-40.0, 40.0):
        v = tu.values({k: jnp.float32(big) for k in z0})
        assert 10.0 <= float(v["controller.K2g"]) <= 100.0 and 2.0 <= float(v["factors.p"]) <= 12.0
    cfg = tu.config_at({k: jnp.float32(1.0) for k in z0})
    assert cfg.controller.K1g[0] == pytest.approx(1500.0 * float(tu.values({k: jnp.float32(1.0) for k in z0})
                                                                 ["controller.K1g"]), rel=1e-5)
    assert tu.base_cfg.scenario.path_depth > 0, "the scan path is fixed at the base design"


@pytest.fixture(scope="module")
def fd_problem():
    """float64: a 0.5 s rollout in which the probe reaches the neck (recovery of 0.3 s: contact at ≈ 0.3 s,
    then scanning), objective = contact-force error + tracking error, parameters K2g and f_0."""
    with jax.enable_x64(True):
        tu = tune.Tune({"overrides": quiet(0.5, **{"modes.T_rec": 0.3, "sensing.ft_noise": 0.0,
                                                   "sensing.camera_noise": 0.0}),
                        "params": {"controller.K1g": {"bounds": [0.3, 3.0]}, "factors.f_0": {"bounds": [4.0, 40.0]}},
                        "weights": {"force_err": 1.0, "tracking_err": 1000.0}})
        geo = scenario.geometry(load_scene())
        item = rollout.take(rollout.make_batch(tu.base_cfg, geo, 1, 0), 0)
        z = {k: jnp.float64(v) for k, v in tu.z0().items()}
        yield tu, item, z


def test_engines_match_float64_finite_differences_across_contact(fd_problem):
    tu, item, z = fd_problem
    with jax.enable_x64(True):
        fwd, _ = tune.gradient_fn(tu, "forward", "loop")
        rev, _ = tune.gradient_fn(tu, "reverse", "loop")
        v, terms, g_f = fwd(z, *item)
        v_r, _, g_r = rev(z, *item)
        f_contact_seen = float(terms["force_err"]) > 0
        assert f_contact_seen, "the horizon includes scanning in contact"
        h = 1e-5
        for k in z:
            e = {n: jnp.float64(h * (n == k)) for n in z}
            vp = fwd({n: z[n] + e[n] for n in z}, *item)[0]
            vm = fwd({n: z[n] - e[n] for n in z}, *item)[0]
            fd = (float(vp) - float(vm)) / (2 * h)
            assert abs(fd) > 1e-3, (k, fd)
            # tolerance: 1e-4 relative (float64; the contact solver's one iteration is smooth in the state)
            np.testing.assert_allclose(float(g_f[k]), fd, rtol=1e-4, err_msg=k)
            np.testing.assert_allclose(float(g_r[k]), float(g_f[k]), rtol=1e-7, err_msg=k)
        assert float(v_r) == pytest.approx(float(v), rel=1e-12)


def test_tuning_reaches_a_known_optimum(tmp_path):
    """Tune the K1g scale s so the steady contact force is 11 N on a path designed for 10 N.  With the
    default law the steady force solves f = (1 − a_f(f)) s K1z (δ − f/k_neck), so
    s* = f / ((1 − a_f(f)) K1z (δ − f/k_neck)) at f = 11 N."""
    over = quiet(2.5, **{"modes.T_rec": 0.5})
    tu = tune.Tune({"overrides": over, "params": {"controller.K1g": {"bounds": [0.5, 4.0]}}, "settle": 1.5,
                    "weights": {"force_err": 1.0}, "target_force": 11.0, "steps": 14, "batch": 1, "lr": 0.15,
                    "clip": 10.0, "checkpoint_every": 7, "eval": {"search": False}})
    cfg = tu.base_cfg
    k_neck = scenario.geometry(load_scene()).neck_k
    f = 11.0
    from hicjax import factors

    fp = config.study_params(cfg).factors
    a_f = float(factors.a_f(jnp.float32(f), fp))
    s_star = f / ((1 - a_f) * cfg.controller.K1g[2] * (cfg.scenario.path_depth - f / k_neck))
    res = tune.run(tu, str(tmp_path / "tune"), log=lambda *_: None)
    assert res["status"] == "done"
    s = res["final"]["controller.K1g"]
    assert s == pytest.approx(s_star, rel=0.08), (s, s_star)
    hist = json.load(open(tmp_path / "tune" / "result.json"))
    assert hist["best"]["objective"] < 0.5, "the force error is small at the end"
    assert config.load(str(tmp_path / "tune" / "best.yaml")).controller.K1g[2] > cfg.controller.K1g[2]


def _fake_tune(tmp_path, name, steps=6):
    """A tuning run whose batch gradient is a quadratic bowl in z (the loop's logic, no simulation)."""
    tu = tune.Tune({"overrides": quiet(1.0), "params": {"controller.K2g": {"bounds": [10.0, 100.0]}},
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
    with pytest.raises(ConfigError, match="different tuning run"):
        tune.run(tune.Tune({"overrides": quiet(1.0), "params": {"factors.p": {"bounds": [2.0, 12.0]}}}), out2,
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
