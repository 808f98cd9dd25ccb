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


@pytest.mark.skipif(not WARP, reason="needs warp-lang (pip install 'hicjax[warp]')")
def test_warp_worlds_of_a_batch_step_as_one_world():
    """64 worlds, each with joint 4 pushed 2 cm past its upper limit (the limit's constraint row active) and a
    12 N push of the neck's tissue on the probe, stepped together under MuJoCo Warp: no world's step overflows a
    buffer (scene.warp_sizes: the scene has no MuJoCo contact, its rows are the joint limits'; the solver's
    iteration cap, always reached at one iteration, is not an overflow), and every world's step equals the single
    world's."""
    from hicjax.sim.scene import init_data, load_scene, mjx, overflow

    scene = load_scene(physics="warp")
    ids = scene.ids
    jnp = jax.numpy

    def pressed(_):
        d = init_data(scene)
        push = jnp.zeros(6, jnp.float32).at[2].set(12.0)
        return d.replace(qpos=d.qpos.at[3].set(jnp.float32(scene.mj.jnt_range[3, 1] + 0.02)),
                         xfrc_applied=d.xfrc_applied.at[ids.probe_body].set(push))

    one = jax.jit(lambda d: mjx.step(scene.mx, d))(pressed(0))
    batch = jax.jit(jax.vmap(lambda i: mjx.step(scene.mx, pressed(i)), axis_name="rollouts"))(jnp.arange(64))
    assert float(one.qfrc_constraint[3]) < -1.0, "the limit pushes joint 4 back"
    np.testing.assert_allclose(np.asarray(batch.qacc), np.broadcast_to(np.asarray(one.qacc), batch.qacc.shape),
                               rtol=1e-4, atol=1e-3)
    assert int(jnp.max(jax.vmap(lambda d: overflow(scene, d))(batch))) == 0
