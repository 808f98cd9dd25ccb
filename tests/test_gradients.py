"""Gradients through whole rollouts, in float64: both tuning engines against central finite differences
across the contact onset, and a tuning problem with a known optimum.

One objective serves the module (one compile per engine): a quiet scan whose recovery reaches the neck at
t ≈ 0.2 s; the contact force rises from 0 to ~10 N and settles; the objective is the squared error of the
scanning force to 11 N in the windows after ``SETTLE`` [s] (the objective's ``force_err`` term, with ``incomplete`` and
``rate_margin`` beside it), on a path fixed at the depth designed for 10 N at the base gains
(scenario.path_depth set, so the depth does not follow the gains), and the parameter is the scale s of the
main-task stiffness K1g.  The
steady force f then solves f = (1 − a_f(f)) s K1z (δ − f/k_neck), so the optimum is known in closed form.

The float64 work runs in a subprocess: after float64 MJX rollouts, float32 rollouts of the same scene in
the same process failed to lower with mixed f32/f64 operands (seen in the sweep tests; MJX appears to cache
per-model constants across the two float widths), so the module keeps float64 out of the test process.
"""

import json
import os
import subprocess
import sys
import tempfile

import pytest

from hicjax.core.config import EVENTS
from tests.conftest import child

DURATION, SETTLE, TARGET = 1.0, 0.7, 11.0  # [s], [s], [N]


def spec(**extra):
    # recovery as one min-jerk of 0.3 s, so that the probe meets the neck at ≈ 0.2 s (its landing descent alone
    # would take ≥ 0.9 s of the 1 s horizon)
    return {"overrides": {"scenario.duration": DURATION, "scenario.known_at": [0.02, 0.02],
                          "scenario.randomize_model": False, "modes.T_rec": 0.3, "modes.approach_speed": 0.0,
                          "run.stride": 5,
                          **{f"scenario.{e}.prob": 0.0 for e in EVENTS}},
            "params": {"controller.K1g": {"bounds": [0.25, 4.0]}},
            "weights": {"force_err": 4.0, "incomplete": 1.0, "rate_margin": 0.01},  # force_err × 4 = (f − 11 N)²
            "target_force": TARGET, "settle": SETTLE, **extra}


TUNING = {"steps": 12, "batch": 1, "lr": 0.1, "clip": 10.0, "checkpoint_every": 12,
          "validation": {"rollouts": 1, "every": 12}}
H = 1e-6  # central-difference step in z

CHILD = r"""
import json, sys, tempfile
import jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
from hicjax.core import config
from hicjax.control import factors, stiffness
from hicjax.cycle import batch, plan
from hicjax.sim import dynamics, scenario
from hicjax.tuning import engines, tune, tunespec
spec, tuning, target, h = json.loads(sys.argv[1])
cfg0 = config.load(None, spec["overrides"])  # the path fixed at the base design's depth
spec["overrides"]["scenario.path_depth"] = float(stiffness.design_depth(
    cfg0.scenario.target_force, plan.make_plan(cfg0).geometry.neck_k, factors.factor_params(cfg0), cfg0.controller.K1g[2],
    cfg0.scenario.force_limit))
tu = tunespec.Tune(spec)
pl = tu.plan()
scene, geo = pl.scene, pl.geometry
item = batch.take(pl.batch(1, tu.seed), 0)
z = tu.z0()
grad_f, jvp = engines.gradient_fn(tu, "forward", "loop")
v_f, _, g_f = grad_f(z, *item)
v_r, _, g_r = engines.gradient_fn(tu, "reverse", "loop")[0](z, *item)
zero = {"controller.K1g": jnp.float64(0.0)}
at = lambda dz: float(jvp({"controller.K1g": z["controller.K1g"] + dz}, zero, *item)[0])
fd = (at(h) - at(-h)) / (2 * h)
cfg = tu.base_cfg
a_f = float(factors.a_f(jnp.float64(target), factors.factor_params(cfg)))
s_star = target / ((1.0 - a_f) * cfg.controller.K1g[2] * (cfg.scenario.path_depth - target / geo.neck_k))
tu2 = tunespec.Tune({**spec, **tuning})
def values(z_, b):  # the validation through the compiled jvp (zero tangent): no float64 value program to compile
    out = [jvp(z_, zero, *batch.take(b, i))[:2] for i in range(b.keys.shape[0])]
    return (np.array([float(v) for v, _ in out]), {k: np.array([float(a[k]) for _, a in out]) for k in out[0][1]})
res = tune.run(tu2, tempfile.mkdtemp(), log=lambda *_: None, values=values)
json.dump({"dtype": str(z["controller.K1g"].dtype), "v_f": float(v_f), "v_r": float(v_r),
           "g_f": float(g_f["controller.K1g"]), "g_r": float(g_r["controller.K1g"]), "fd": fd,
           "tcp_above_neck": float(dynamics.kinematics(scene, jnp.asarray(scene.q_home)).p[2])
                             - float(geo.patient_p[2] + geo.neck_radius),
           "same_engines": tu2.loss_digest() == tu.loss_digest(), "s_star": s_star, "status": res["status"],
           "s": res["final"]["controller.K1g"], "objectives": [r["objective"] for r in res["history"]]}, sys.stdout)
"""


def start_child():
    """The float64 child (started by conftest at collection, so its ~4 min of compiling overlaps the other modules)."""
    out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
    env = {**os.environ, "JAX_PLATFORMS": os.environ.get("JAX_PLATFORMS", "cpu")}
    args = json.dumps([spec(), TUNING, TARGET, H])
    return subprocess.Popen([sys.executable, "-c", CHILD, args], env=env, stdout=out, stderr=err), out, err



@pytest.fixture(scope="module")
def result():
    proc, out, err = child(__name__, start_child)
    rc = proc.wait(timeout=1500)
    out.seek(0), err.seek(0)
    assert rc == 0, err.read().decode()[-3000:]
    return json.loads(out.read().decode())


def test_engines_match_finite_differences_across_the_contact_onset(result):
    """Forward (jvp) and reverse (checkpointed scan) against float64 central FD, h = 1e-6 in z.
    Tolerances: the engines agree to 1e-6 relative; FD to 1e-4 relative (its truncation error is
    O(h²) ≈ 1e-12)."""
    r = result
    print(f"objective {r['v_f']:.6g} N²; d/dz: forward {r['g_f']:.9g}, reverse {r['g_r']:.9g}, FD {r['fd']:.9g}")
    assert r["dtype"] == "float64"
    assert r["v_f"] == pytest.approx(r["v_r"], rel=1e-12)
    assert abs(r["g_f"]) > 1.0, "the objective must depend on the stiffness"
    assert r["g_r"] == pytest.approx(r["g_f"], rel=1e-6)
    assert r["fd"] == pytest.approx(r["g_f"], rel=1e-4)
    # the differentiated horizon crosses the contact onset: the probe starts above the neck, free of contact,
    # and ends pressing on it at ~10 N (an objective of ≈ (11 − 10)² N²)
    assert r["tcp_above_neck"] > 0.03
    assert 0.3 < r["v_f"] < 3.5


def test_tuning_reaches_the_known_optimum(result):
    """s* = f / ((1 − a_f(f)) K1z (δ − f/k_neck)) at f = 11 N; tuning from s = 1 (10 N) gets within 10 %: the closed form leaves out the 0.2 mm contact penetration (+2.6 % on s*, from the
    calibration's 10.18 mm at 10 N) and the force's remaining transient in the scored windows; measured: s* =
    1.479, tuned 1.52 after 12 steps (1.64 after 16: the valley is flat), objective 1.68 → 0.06 N²."""
    r = result
    obj = r["objectives"]
    print(f"s* = {r['s_star']:.4f} (closed form), tuned s = {r['s']:.4f}; objective {obj[0]:.4g} → {obj[-1]:.4g} N²")
    assert r["same_engines"], "same objective: the engines compiled for the FD test are reused"
    assert r["status"] == "done"
    assert r["s_star"] > 1.2, "the problem must ask for a real change"
    assert r["s"] == pytest.approx(r["s_star"], rel=0.10)
    assert obj[-1] < obj[0] - 1.0 and obj[0] > 1.0
