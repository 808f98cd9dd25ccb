"""run.physics: the simulator's implementation (MJX's JAX one, or MuJoCo Warp when warp-lang is installed)."""

import importlib.util

import jax
import numpy as np
import pytest

from hicjax.core import config
from hicjax.core.config import ConfigError
from hicjax.sim import scene as scene_mod
from hicjax.sim.scene import is_warp
from hicjax.cycle import plan
from hicjax.cycle.batch import take
from hicjax.tuning import tunespec

WARP = importlib.util.find_spec("warp") is not None


def test_tuning_refuses_warp_with_a_clear_message():
    with pytest.raises(tunespec.TuneError, match="no autodiff.*run.physics: jax"):
        tunespec.Tune({"overrides": {"run.physics": "warp"}, "params": {"controller.K2g": {"bounds": [10.0, 200.0]}}})


def test_an_unknown_physics_is_refused():
    with pytest.raises(ConfigError, match="physics"):
        config.load(overrides={"run.physics": "mujoco"})


def test_the_default_plan_simulates_with_jax():
    assert not is_warp(plan.make_plan(config.load()).scene)


def test_warp_without_warp_lang_says_what_to_install(monkeypatch):
    """Without warp-lang (simulated where it is installed: MJX's own flag says it is absent, and no scene is
    cached) the option names the extra to install."""
    if WARP:
        from mujoco.mjx import warp as mjx_warp

        monkeypatch.setattr(mjx_warp, "WARP_INSTALLED", False)
    monkeypatch.setattr(scene_mod, "_PACKAGED", {})
    with pytest.raises(ConfigError, match=r"pip install 'hicjax\[warp\]'"):
        plan.make_plan(config.load(overrides={"run.physics": "warp"}))


@pytest.mark.skipif(not WARP, reason="needs warp-lang (pip install 'hicjax[warp]')")
def test_warp_closed_loop_agrees_with_jax():
    """The same randomized rollout (probe mass, neck stiffness, joint damping varied) for 0.2 s under both
    implementations: the option is honoured and the physics agree to float32 round-off."""
    cfg = config.load("configs/default.yaml", {"scenario.duration": 0.2, "run.stride": 1})
    out = {}
    for physics in ("jax", "warp"):
        pl = plan.make_plan(config.apply_overrides(cfg, {"run.physics": physics}))
        assert is_warp(pl.scene) == (physics == "warp")
        sc, var, key = take(pl.batch(1, 11), 0)
        out[physics] = jax.jit(pl.rollout)(pl.params, sc, var, key)[1]
    assert float(np.max(np.abs(np.asarray(var.probe_mass) - 1.0))) > 0.0, "a varied model"
    np.testing.assert_allclose(out["warp"].qpos, out["jax"].qpos, atol=1e-5)
    np.testing.assert_allclose(out["warp"].f_contact, out["jax"].f_contact, atol=1e-3)
