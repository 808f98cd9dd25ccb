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
def test_warp_contacts_of_a_batch_are_all_kept():
    """64 worlds, each with the neck pressed 1 cm into the probe at home (the patient raised), stepped
    together under MuJoCo Warp: the contact pool is sized for the 64 (scene.warp_sizes: MJX's default was 48
    contacts for the whole batch), no world's step overflows a buffer (the solver's iteration cap, always reached
    at one iteration, is not an overflow), and every world's contact force equals the single world's."""
    from hicjax.sim.scene import init_data, load_scene, mjx, overflow

    import mujoco

    scene = load_scene(physics="warp")
    ids, m = scene.ids, scene.mj
    jnp = jax.numpy
    native = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, native, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home"))
    mujoco.mj_forward(m, native)
    gap = native.site_xpos[ids.tcp_site][2] - (native.geom_xpos[ids.neck_geom][2] + m.geom_size[ids.neck_geom][0])

    def pressed(_):
        d = init_data(scene)
        return d.replace(qpos=d.qpos.at[ids.patient_qpos[2]].set(jnp.float32(gap + 0.01)))

    one = jax.jit(lambda d: mjx.step(scene.mx, d))(pressed(0))
    batch = jax.jit(jax.vmap(lambda i: mjx.step(scene.mx, pressed(i)), axis_name="rollouts"))(jnp.arange(64))
    f_one = float(one.qfrc_constraint[ids.neck_dof])
    assert f_one < -1.0, "the probe presses the neck down"
    np.testing.assert_allclose(np.asarray(batch.qfrc_constraint[:, ids.neck_dof]), f_one, rtol=1e-4)
    assert int(jnp.max(jax.vmap(lambda d: overflow(scene, d))(batch))) == 0
    # the pool holds every world's contacts (on a CPU MuJoCo Warp steps the worlds one by one and shares nothing;
    # on a GPU one kernel steps them all from this pool, and a pool of 48 overflowed at batch size: measured)
    assert int(batch._impl.naconmax) >= 64 * 2 * scene.mj.npair
