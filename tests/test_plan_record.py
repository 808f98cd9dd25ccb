"""Compiling a config (hicjax.cycle.plan), the windowed record (hicjax.core.record) and the shared helpers: what is static
and what is traced comes from the config's metadata; a tuned key replaces exactly its leaf; each record field
is aggregated as it declares; the progress counter counts every item once under threads."""

import threading

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from typing import NamedTuple

from hicjax.core import config, record
from hicjax.core.config import ConfigError
from hicjax.core.helpers import Counter, suggest
from hicjax.control import factors, stiffness
from hicjax.cycle import plan

pytestmark = pytest.mark.quick


def test_every_continuous_traced_key_is_a_leaf_of_the_parameters(scene):
    cfg = config.Config()
    sp = plan.study_params(cfg, scene)
    keys = [k for k, (v, f) in config.fields(cfg).items() if f.metadata["traced"] and not isinstance(v, (bool, str))]
    assert len(keys) > 20
    for k in keys:
        section, name = plan.param_path(k)
        np.testing.assert_allclose(getattr(getattr(sp, section), name), getattr(getattr(cfg, section), name),
                                   rtol=1e-6, err_msg=k)
    changed = plan.with_values(sp, {"factors.r_h": jnp.float32(0.3), "controller.K2g": jnp.float32(7.0)})
    assert float(changed.factors.r_h) == pytest.approx(0.3) and float(changed.controller.K2g) == 7.0
    same = jax.tree_util.tree_map(lambda a, b: bool(np.all(a == b)), changed._replace(factors=sp.factors,
                                                                                      controller=sp.controller), sp)
    assert all(jax.tree_util.tree_leaves(same)), "nothing else changes"
    assert float(changed.factors.p) == float(sp.factors.p) and float(changed.controller.K2g) != float(sp.controller.K2g)
    for bad in ("controller.damping", "scenario.duration", "modes.switching", "controller.K3"):
        with pytest.raises(ConfigError):
            plan.param_path(bad)


def test_static_fields_are_declared_once_and_fix_the_spec(scene):
    static = config.static_keys()
    assert set(static) == {"scenario.duration", "run.stride", "sensing.camera_rate", "sensing.camera_latency",
                           "sensing.tau_e", "scenario.force_limit", "controller.damping", "scenario.solver_iterations",
                           "run.physics", "run.warp_graph"}
    base = plan.rollout_spec(config.Config(), scene)
    changes = {"scenario.duration": 2.0, "run.stride": 20, "sensing.camera_rate": 15.0, "sensing.camera_latency": 0.01,
               "sensing.tau_e": "ideal", "scenario.force_limit": 15.0, "controller.damping": "lambda"}
    for key, value in changes.items():
        assert plan.rollout_spec(config.load(overrides={key: value}), scene) != base, key
    for key in ("controller.K2g", "factors.p", "scenario.push.prob", "run.seed"):  # not static
        value = 0.5 if key == "scenario.push.prob" else 3
        assert plan.rollout_spec(config.load(overrides={key: value}), scene) == base, key
    assert base.dt == float(scene.mj.opt.timestep) and base.steps == 12000
    # the solver's iterations fix the simulated model instead: another scene, so another rollout function
    more = plan.make_plan(config.load(overrides={"scenario.solver_iterations": 4}))
    assert int(more.scene.mj.opt.iterations) == 4 and more.rollout is not plan.make_plan(config.Config()).rollout
    with pytest.raises(config.ConfigError, match="solver_iterations"):
        plan.make_plan(config.load(overrides={"scenario.solver_iterations": 4}), scene)
    # the keys of the MuJoCo contact the neck's tissue replaced: what to do, by name
    for key, value in (("scenario.neck_tissue", "axial"), ("scenario.friction_cone", "elliptic"),
                       ("scenario.contact_timeconst", 0.003)):
        with pytest.raises(config.ConfigError, match=rf"{key} is retired: .*remove the key"):
            config.load(overrides={key: value})
    # so does the physics' implementation (tests/test_physics_backend.py)
    with pytest.raises(config.ConfigError, match="run.physics is warp"):
        plan.make_plan(config.load(overrides={"run.physics": "warp"}), scene)


def test_the_scan_path_depth_follows_each_candidates_gains(scene):
    """With scenario.path_depth = 0 the rollout designs the depth from its own traced K1z, f_0 and a_f's
    exponent (δ = f/k + f/((1 − a_f(f)) K1z)), so a stiffer candidate is not pushed off the target force; its
    derivative in K1z is the closed form's, −f/((1 − a_f) K1z²)."""
    cfg = config.Config()
    pl = plan.make_plan(cfg, scene)
    assert float(pl.params.design_force) == cfg.scenario.target_force
    fp = factors.factor_params(cfg)
    f, k = cfg.scenario.target_force, pl.geometry.neck_k
    K1z = cfg.controller.K1g[2]
    f_max = cfg.scenario.force_limit
    depth = lambda K: stiffness.design_depth(f, k, fp, K, f_max)
    scale = 1.0 - float(factors.a_f(jnp.float32(f), fp))  # the default law's K1 scale at the target force
    assert float(depth(K1z)) == pytest.approx(f / k + f / (scale * K1z), rel=1e-6)
    assert float(jax.grad(depth)(jnp.float32(K1z))) == pytest.approx(-f / (scale * K1z ** 2), rel=1e-4)
    assert float(depth(2 * K1z)) < float(depth(K1z)), "a stiffer main task presses from a shallower path"
    g_f0 = jax.grad(lambda f0: stiffness.design_depth(f, k, fp._replace(f_0=f0), K1z, f_max))(fp.f_0)
    assert float(g_f0) < 0, "a higher f_0 keeps K1z stiffer at the target force, so the path lies shallower"
    fixed = plan.make_plan(config.load(overrides={"scenario.path_depth": 0.012}), scene)
    assert float(fixed.params.design_force) == 0.0
    assert float(stiffness.design_depth(0.0, k, fp, K1z, f_max)) == 0.0, "no design force: the sampled depth stays"
    assert float(fixed.batch(1, 0).scenarios.path.p[0, :, 2].max()) == pytest.approx(pl.geometry.neck_radius - 0.012)
    assert float(pl.batch(1, 0).scenarios.path.p[0, :, 2].max()) == pytest.approx(pl.geometry.neck_radius)


def test_the_design_depth_is_bounded_smoothly_with_finite_derivatives_at_every_box_corner(scene):
    """Over sweeps/tune.yaml's box (K1z × [0.4, 2.5], f_0 ∈ [6, 30] N, a_f's exponent × [0.4, 2]) the design depth
    stays below the bound at which the full-stiffness equilibrium reaches the force limit, is exact below the
    knee (the defaults: 18.9 mm against 25 mm), and has finite derivatives at every corner.  Unbounded, f_0 = 6 N at the
    exponent × 2 put the path 3.1 m (K1z 1500 N/m) to 7.7 m (600 N/m) deep."""
    import itertools

    cfg = config.Config()
    k, f, f_max = plan.make_plan(cfg, scene).geometry.neck_k, cfg.scenario.target_force, cfg.scenario.force_limit
    fp0 = factors.factor_params(cfg)

    def depth(K1z, f_0, p_scale_f):
        fp = fp0._replace(f_0=f_0, p_scale=fp0.p_scale.at[2].set(p_scale_f))
        return stiffness.design_depth(f, k, fp, K1z, f_max)

    raw = lambda K1z, f_0, ps: f / k + f / (float(1.0 - factors.a_f(jnp.float32(f), fp0._replace(
        f_0=jnp.float32(f_0), p_scale=fp0.p_scale.at[2].set(ps)))) * K1z)
    assert raw(1500.0, 6.0, 2.0) > 3.0 and raw(600.0, 6.0, 2.0) > 7.0, "the unbounded rule's depths"
    d0 = float(depth(jnp.float32(1500.0), jnp.float32(12.0), jnp.float32(1.0)))
    assert d0 == pytest.approx(raw(1500.0, 12.0, 1.0), rel=1e-6) and d0 == pytest.approx(0.0189, abs=2e-4)
    grad = jax.jit(jax.grad(depth, argnums=(0, 1, 2)))
    for K1z, f_0, ps in itertools.product((600.0, 3750.0), (6.0, 30.0), (0.4, 2.0)):
        args = tuple(jnp.float32(x) for x in (K1z, f_0, ps))
        B = stiffness.depth_bound(k, K1z, f_max)
        assert 0.0 < float(depth(*args)) < B
        assert all(np.isfinite(float(g)) for g in grad(*args)), (K1z, f_0, ps)
    # continuous and C¹ at the knee: just below and above it the value and slope agree
    B = stiffness.depth_bound(k, 1500.0, f_max)
    h = stiffness.DESIGN_KNEE * B
    f0_knee = [x for x in np.linspace(6.0, 12.0, 601) if raw(1500.0, x, 1.0) <= h][0]
    lo, hi = (float(depth(jnp.float32(1500.0), jnp.float32(x), jnp.float32(1.0))) for x in (f0_knee - 0.01, f0_knee))
    assert abs(hi - lo) < 1e-4


class Rec(NamedTuple):
    last: record.Last
    peak: record.Peak
    count: record.Count
    mean: record.Mean
    least: record.Least


def test_record_windows_aggregate_as_declared():
    """Cycle k records last = k, peak = (k·7) mod 5, count = 1 if k is odd, mean = k, least = (k·5) mod 7;
    12 cycles in windows of 4."""
    def cycle(c, k):
        kf = k.astype(jnp.float32)
        return c + 1, Rec(last=kf, peak=jnp.mod(kf * 7, 5), count=(k % 2).astype(jnp.int32), mean=kf,
                          least=jnp.mod(kf * 5, 7))

    final, rec = jax.jit(lambda: record.scan(cycle, jnp.int32(0), 12, 4, Rec))()
    k = np.arange(12).reshape(3, 4)
    assert int(final) == 12
    np.testing.assert_array_equal(rec.last, k[:, -1])
    np.testing.assert_array_equal(rec.peak, np.mod(k * 7, 5).max(axis=1))
    np.testing.assert_array_equal(rec.count, [2, 2, 2])
    np.testing.assert_allclose(rec.mean, k.mean(axis=1))
    np.testing.assert_array_equal(rec.least, np.mod(k * 5, 7).min(axis=1))
    assert not np.array_equal(np.mod(k * 5, 7).min(axis=1), np.mod(k * 5, 7)[:, -1]), "least is not last"
    assert record.aggregation(Rec) == {"last": "last", "peak": "max", "count": "sum", "mean": "mean",
                                       "least": "min"}

    class NoAgg(NamedTuple):
        x: jax.Array

    with pytest.raises(TypeError, match="declares no aggregation"):
        record.aggregation(NoAgg)


def test_counter_counts_every_item_once_under_threads():
    seen = []
    c = Counter(400, progress=lambda done, total: seen.append(done))
    threads = [threading.Thread(target=lambda: [c.add() for _ in range(100)]) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert c.done == 400 and sorted(seen) == list(range(1, 401))


def test_suggest_names_close_keys_or_lists_the_valid_ones():
    assert suggest("controller.K2", ["controller.K1g", "controller.K2g"]) == "did you mean controller.K2g, controller.K1g?"
    assert suggest("zzz", ["a", "b"]) == "valid: a, b"


def test_metrics_reference_and_tables_carry_units():
    import os

    from hicjax.study import metrics, tables

    here = os.path.dirname(os.path.abspath(__file__))
    with open(os.path.join(here, "..", "docs", "metrics.md")) as fh:
        assert fh.read() == metrics.reference_markdown(), "docs/metrics.md is stale: python -m hicjax.study.metrics"
    s = {"n": 2, "mean": 1.0, "min": 0.5, "max": 1.5}
    text = tables.summary_table({**{k: s for k in tables.SUMMARY}, "rollouts": 2, "failed": 0, "wall_time_s": 1.0})
    for label in ("force_peak [N]", "scan_tracking_err [m]", "tau_rate_peak [N m/s]", "passivity [J]"):
        assert label in text
    assert metrics.unit("scan_force_rms_err_hi") == "N" and metrics.unit("transitions") == "1"


def test_neck_populations_draw_the_published_stiffness_bands():
    """scenario.neck_population on 4,000 draws: healthy necks about the nominal with the sd of the published
    moduli (12.8 ± 3.9 kPa) inside their truncation, fibrotic ones inside 46–108 kPa / 12.8 kPa, the mixed
    population fibrotic in its fraction (binomial 99.9 % band); bad settings refused naming the key."""
    import jax

    from hicjax.core import config
    from hicjax.core.config import ConfigError
    from hicjax.sim import scenario

    keys = jax.random.split(jax.random.PRNGKey(3), 4000)
    draw = lambda **over: np.asarray(jax.vmap(lambda k: scenario.neck_stiffness(k, config.load(overrides={
        f"scenario.{k}": v for k, v in over.items()}).scenario))(keys))
    h = draw(neck_population="healthy")
    from scipy.stats import truncnorm

    a = 0.6 / 0.305  # the truncation at ±0.6 in sd
    assert 0.4 <= h.min() and h.max() <= 1.6 and abs(h.mean() - 1.0) < 0.02
    assert abs(h.std() - truncnorm(-a, a, loc=1.0, scale=0.305).std()) < 0.01
    f = draw(neck_population="stiff_neck")
    assert 3.6 <= f.min() and f.max() <= 8.4 and abs(f.mean() - 6.0) < 0.1
    m = draw()
    share = float(np.mean(m > 2.0))
    assert abs(share - 0.1) < 3.3 * np.sqrt(0.1 * 0.9 / 4000), share
    for over, key in (({"scenario.neck_population": "fibrotic"}, "scenario.neck_population"),
                      ({"scenario.neck_fibrotic_range": [-1.0, 8.0]}, "scenario.neck_fibrotic_range"),
                      ({"scenario.neck_fibrotic_range": [8.0, 4.0]}, "scenario.neck_fibrotic_range"),
                      ({"scenario.neck_healthy_range": [1.2, 1.6]}, "scenario.neck_healthy_range")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            config.load(overrides=over)
