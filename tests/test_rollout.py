"""Closed-loop rollouts: scripted interactions drive their modes, experiment 2, a randomized batch and its
run directory.  One rollout function is compiled for the whole module.  (The momentum observer in closed
loop: tests/test_controller.py.)"""

import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import hicjax
from hicjax.core import config
from hicjax.sim import scenario
from hicjax.control import factors, modes, stiffness
from hicjax.cycle import batch, plan, rollout
from hicjax.study import experiment, metrics
from hicjax import render

DURATION = 6.0  # [s] every rollout of this module has this length, so one compile serves all


def scripted(**events):
    """A config with only the given events, at fixed times: name=(onset, duration, magnitude)."""
    over = {"scenario.duration": DURATION, "scenario.known_at": [0.3, 0.3], "scenario.randomize_model": False}
    for name in config.EVENTS:
        if name in events:
            t0, dur, mag = events[name]
            over.update({f"scenario.{name}.prob": 1.0, f"scenario.{name}.onset": [t0, t0],
                         f"scenario.{name}.duration": [dur, dur], f"scenario.{name}.magnitude": [mag, mag]})
        else:
            over[f"scenario.{name}.prob"] = 0.0
    return config.load(overrides=over)


@pytest.fixture(scope="module")
def sim(scene):
    rs = plan.make_plan(scripted(), scene).spec

    def run(cfg, neck_stiffness=None):
        """The config's first rollout; ``neck_stiffness``: that neck's scale × nominal instead (its damping × √)."""
        pl = plan.make_plan(cfg, scene)
        assert pl.spec == rs
        b = pl.batch(1)
        if neck_stiffness is not None:
            v = b.variations
            b = b._replace(variations=v._replace(neck_stiffness=jnp.full_like(v.neck_stiffness, neck_stiffness),
                                                 neck_damping=v.neck_damping * np.sqrt(neck_stiffness)))
        # the path experiment.run takes (its arguments placed on the device the same way): one compile with it
        tr = batch.run_batch(pl.rollout, pl.params, b, strategy="loop")
        return rollout.Trajectory(*(x[0] for x in tr))

    return run


def mode_at(tr, t0, t1):
    """The modes seen in [t0, t1]."""
    sel = (tr.t >= t0) & (tr.t <= t1)
    return set(int(m) for m in tr.mode[sel])


@pytest.fixture(scope="module")
def quiet(sim):
    return sim(scripted())


def test_undisturbed_scan_waits_recovers_and_scans(quiet):
    assert mode_at(quiet, 0.0, 0.25) == {modes.WAITING}, "no trajectory before 0.3 s"
    assert modes.RECOVERY in mode_at(quiet, 0.3, 1.0)
    assert mode_at(quiet, 2.5, DURATION) == {modes.SCANNING}
    late = quiet.t > 2.5
    # the path lies at the design depth (the nominal model: no variation), so the scan settles at the 10 N target
    # (measured 9.93 N) and the probe sits above the path by the main task's compliant yield f / K1z (8.8 mm)
    f = quiet.f_contact[late]
    assert abs(f.mean() - 10.0) < 0.2 and np.ptp(f) < 0.5
    yield_ = np.linalg.norm(quiet.x1_err[late, :3], axis=1)
    np.testing.assert_allclose(yield_, f / quiet.K1[late, 2], atol=5e-4)
    assert np.all(np.diff(quiet.t_p[late]) > 0), "t_p advances while scanning"


def test_a_f_reads_the_measured_force_and_its_lead_steadies_the_press_on_a_fibrotic_neck(sim):
    """Without the lead (factors.f_lead = 0) a_f is a_f of the measured force, and on a 7.5 × stiff neck the
    quiet scan's press limit-cycles, lifting off (docs/results.md: 0–22 N on such a neck); with the default
    lead it stays on the neck near its target."""
    no_lead = sim(config.apply_overrides(scripted(), {"factors.f_lead": 0.0}), neck_stiffness=7.5)
    late = no_lead.t > 2.5
    fp = factors.factor_params(config.load())
    a_f = np.array([float(factors.a_f(jnp.float32(x), fp)) for x in no_lead.f_z[late][::50]])
    np.testing.assert_allclose(no_lead.a[late, 2][::50], a_f, atol=1e-5)  # a_f of the measured force
    f0 = no_lead.f_contact[late]
    assert f0.min() < 1.0 and f0.max() > 17.0, "without the lead the press lifts off and overshoots"
    led = sim(scripted(), neck_stiffness=7.5)
    f1 = led.f_contact[late]
    assert f1.min() > 4.0 and f1.max() < 16.0 and abs(f1.mean() - 10.0) < 1.5


def test_grasp_drives_guiding(sim):
    tr = sim(scripted(grasp=(3.0, 1.5, 0.06)))
    assert modes.GUIDING in mode_at(tr, 3.4, 4.8)
    assert modes.GUIDING not in mode_at(tr, 0.0, 2.9)
    sel = (tr.t > 3.7) & (tr.t < 4.8)
    assert tr.K1[sel, 0].min() < 0.1 * 1500, "the robot goes soft while guided"


EXPERIMENT2 = {"approach": (2.5, 1.5, 0.02), "contact": (4.5, 1.0, 20.0)}


@pytest.fixture(scope="module")
def experiment2(sim, scene):
    """Experiment 2 scripted: the hand approaches the elbow (2.5-4 s), later pushes it with 20 N (4.5-5.5 s);
    the default, no avoiding motion (Δ = 0), no a_n compliance, and neither; (trajectory, metrics) each."""
    out = {}
    for name, over in {"default": {}, "no_avoiding": {"modes.delta": 0.0},
                       "no_an_compliance": {"modes.an_compliance": False},
                       "still_and_stiff": {"modes.delta": 0.0, "modes.an_compliance": False}}.items():
        cfg = config.apply_overrides(scripted(**EXPERIMENT2), over)
        tr = sim(cfg)
        out[name] = (tr, metrics.rollout_metrics(tr, cfg, float(scene.mj.opt.timestep)))
    return out


def test_experiment2_modes_and_main_task(experiment2):
    """Scanning → avoiding → scanning → contacting → scanning; during both events the main task stays within
    the bounds below (measured: leakage 2.2 mm, ᴱf_z change 1.4 N), the stiffness k_d2 drops in the contact and
    q1 moves away in avoiding."""
    tr, m = experiment2["default"]
    assert modes.AVOIDING in mode_at(tr, 2.6, 4.0) and modes.CONTACTING in mode_at(tr, 4.6, 5.5)
    assert mode_at(tr, 5.8, 6.0) == {modes.SCANNING}
    assert m["null_leakage"] < 0.005 and m["null_force_change"] < 3.0
    base = (tr.t > 2.0) & (tr.t < 2.4)
    contact = (tr.t > 4.8) & (tr.t < 5.3)
    assert tr.K2[contact].min() < 0.5 * tr.K2[base].mean(), "k_d2 drops during the contact"
    assert np.ptp(tr.q1[(tr.t > 2.8) & (tr.t < 3.9)]) > 0.02, "q1 moves away in avoiding"


def test_experiment2_ablations(experiment2):
    """The a_n compliance lets the null space yield to the touch: with x2d still (Δ = 0, so its return from
    avoiding does not enter the yield), the range of x̃2 while contacting is 14.9 mrad compliant against 2.7
    stiff (measured).  The force of the doctor's (force-controlled) push is 20 N either way: compliance shows as
    yield, not as a lower force.  Avoiding keeps the approaching hand off the arm but gains no clearance over
    Δ = 0 here (12.4 against 14.7 mm): q1's swivel moves the elbow along the hand, not away."""
    m, m_still, m_stiff, m_both = (experiment2[k][1] for k in ("default", "no_avoiding", "no_an_compliance",
                                                               "still_and_stiff"))
    for x in (m, m_still, m_stiff, m_both):
        assert x["contact_force"] == pytest.approx(20.0, abs=0.5)
        assert x["avoid_clearance"] > 0.0, "the approaching hand never touches the arm"
    assert m_still["contact_yield"] > 3.0 * m_both["contact_yield"]
    assert abs(m["avoid_clearance"] - m_still["avoid_clearance"]) < 0.005


def test_a_sneeze_on_the_probe_gives_a_n_no_null_space_torque(sim, quiet):
    """A sneeze throws the probe against the neck (contact force up to 26 N): the external torque is the
    probe's wrench alone, so the null-space torque a_n sees, ‖τ̂_e − J1ᵀ F_1e‖, stays below τ_0 / 3 (a_n < 0.002)
    because F_1e, moment included, goes through the observer's own lag.  Measured 0.74 N m; with the F/T
    force at the sensor's cut-off and its moment raw, 1.39 N m.  What remains is the probe's inertia, which the
    F/T sensor reads and the observer does not."""
    cfg = scripted(sneeze=(3.0, 0.1, 0.02))
    tr = sim(cfg)
    event = (tr.t > 2.9) & (tr.t < 4.0)
    assert tr.f_contact[event].max() > 20.0, "the sneeze presses the probe in"
    assert tr.tau_n_peak[event].max() < config.load().factors.tau_0 / 3
    assert tr.a[event, 3].max() < 0.002
    assert quiet.tau_n_peak[quiet.t > 2.0].max() < 0.15, "steady scanning: noise only"
    # the neck, thrown 2 cm in 0.1 s into the probe, feels more than 20 N; a perfectly compliant arm would still feel
    # 19.2 N of it (its inertia accelerated with the neck, measured), the controller's share is the other 8 N: no
    # single share exceeds the limit, so the crossing is "combined" — the controller's alone would not cross
    m = metrics.rollout_metrics(tr, cfg, 1e-3)
    assert m["neck_force_peak"] > 20.0 and m["neck_over_combined"] > 0.0
    assert m["neck_over_controller"] == 0.0 and m["neck_over_doctor"] == 0.0


def test_head_turn_loses_contact_and_recovers(sim):
    tr = sim(scripted(turn=(3.0, 0.8, 0.10)))
    assert modes.RECOVERY in mode_at(tr, 3.0, 4.5)
    assert modes.SCANNING in mode_at(tr, 5.0, DURATION)
    assert tr.f_z[(tr.t > 3.3) & (tr.t < 3.6)].mean() < 2.0, "contact lost while the head is turned"


def test_patient_push_raises_a_f_and_lowers_k1(sim, quiet):
    """The patient pushes the probe back with 12 N: the F/T sensor, between flange and probe, reads the push on top
    of the contact, which the probe–neck contact force does not carry (steady scanning: the two agree)."""
    tr = sim(scripted(push=(3.0, 0.5, 12.0)))
    sel = (tr.t > 3.0) & (tr.t < 3.5)
    # (above the 10 N press by less than the push: a_f, led by the rise, yields before the push is all on)
    assert tr.f_z[sel].max() > 14.0, "the F/T sensor feels the push"
    assert tr.a[sel, 2].max() > 0.8 and tr.K1[sel, 0].min() < 0.3 * 1500, "a_f attenuates k_d1"
    hold = (tr.t > 3.2) & (tr.t < 3.3)
    np.testing.assert_allclose(tr.f_z_peak[hold] - tr.neck_f_peak[hold], 12.0, atol=1.0)
    steady = quiet.t > 2.5
    np.testing.assert_allclose(quiet.neck_f_peak[steady], quiet.f_z_peak[steady], atol=0.3)


def test_patient_lean_is_followed(sim):
    tr = sim(scripted(lean=(3.0, 1.0, 0.015)))
    sel = (tr.t > 3.4) & (tr.t < 3.6)
    # measured: the probe rises 15.7 mm with the neck's 15 mm, the force stays within 8.0-11.3 N.  (Before the
    # neck rode on driven joints it stayed put in MJX while the set-point rose with the patient's frame: the
    # probe rose 8 mm, off the neck, and the force sagged to 2 N.)
    assert tr.p[sel, 2].mean() > tr.p[(tr.t > 2.5) & (tr.t < 2.9), 2].mean() + 0.012, "the probe rises with the neck"
    lean = (tr.t > 3.0) & (tr.t < 4.2)
    assert 7.0 < tr.f_contact[lean].min() and tr.f_contact[lean].max() < 13.0, "the force holds through the lean"
    assert mode_at(tr, 3.0, 4.2) <= {modes.SCANNING, modes.RECOVERY}


def test_sway_is_followed_while_scanning(sim):
    tr = sim(scripted(sway=(2.5, 3.0, 0.01)))
    sel = (tr.t > 2.8) & (tr.t < 5.5)
    assert mode_at(tr, 2.8, 5.5) == {modes.SCANNING}
    # the neck sways ±10 mm: the probe follows it over its whole 20 mm (measured 20.9 mm, with the scan's own
    # motion) and keeps its 10 N (measured 9.57-9.99 N)
    assert abs(np.ptp(tr.p[sel, 0]) - 0.02) < 0.002, "the probe sways with the neck (neck y = world −x)"
    assert abs(tr.f_contact[sel].mean() - 10.0) < 0.3 and tr.f_contact[sel].min() > 9.3


def test_sneeze_shows_as_a_force_peak(sim):
    tr = sim(scripted(sneeze=(3.0, 0.2, 0.015)))
    sel = (tr.t > 3.0) & (tr.t < 3.4)
    before = (tr.t > 2.5) & (tr.t < 2.95)
    # measured 12.0 N against 9.95 N before (18 N with the earlier 0.5 kg tissue mass, whose impact added to it)
    assert tr.f_z_peak[sel].max() > tr.f_z_peak[before].max() + 1.5, "the neck bumps into the probe"
    assert tr.a[sel, 2].max() > np.median(tr.a[before, 2]) + 0.1, "a_f rises with it"
    assert mode_at(tr, 5.0, DURATION) == {modes.SCANNING}, "scanning resumes"


def _with(cfg, **over):
    return config.apply_overrides(cfg, {k.replace("__", "."): v for k, v in over.items()})


# the paper's literal law on a robot without the interface's rate limiter: set-points switch at mode changes, the
# stiffness follows the factors (and the camera's steps) at once, the damping acts on the unfiltered velocity
LITERAL = {"modes.handover_time": 0.0, "controller.stiffness_filter": 0.0, "controller.velocity_filter": 0.0,
           "robot.rate_limit": False, "modes.approach_speed": 0.0, "modes.replan_error": 0.0,
           "controller.damping_rate": 0.0}


def test_hard_switching_jumps_where_the_smooth_law_does_not(sim):
    """The doctor's hand approaches the arm, then pushes a link with 20 N (avoiding ⇄ contacting, 5-7
    transitions after 2 s): with thresholded factors the stiffness switches in one cycle.  Both as the paper's
    literal law (LITERAL); measured after 2 s: peak raw |τ̇| 2598 (hard) against 114 N m/s (smooth), largest
    torque step at a transition 2.6 against 0.06 N m."""
    events = {"approach": (2.5, 1.5, 0.02), "contact": (4.5, 1.0, 20.0)}
    smooth = sim(config.apply_overrides(scripted(**events), LITERAL))
    hard = sim(config.apply_overrides(scripted(**events), {**LITERAL, "modes.switching": "hard"}))
    late = smooth.t > 2.0
    assert smooth.transitions[late].sum() >= 4 and hard.transitions[late].sum() >= 4
    assert hard.raw_rate_peak[late].max() > 10 * smooth.raw_rate_peak[late].max()
    assert hard.raw_rate_peak[late].max() > 1000.0 > smooth.raw_rate_peak[late].max(), "only hard switching would stop"
    assert hard.tau_jump_peak[late].max() > smooth.tau_jump_peak[late].max()


@pytest.mark.parametrize("events", [{"push": (3.0, 0.5, 12.0)}, {"grasp": (3.0, 1.5, 0.06)}], ids=["push", "grasp"])
def test_mode_changes_respect_the_torque_rate_limit_with_the_handover(sim, events):
    """A push that ends scanning, a grasp that begins and ends guiding: the law's own (raw) command stays under
    Franka's 1000 N m/s with the default handover of set-points, stiffness and velocity filtering, and exceeds
    it as the paper's literal law.  Measured after 2 s: push 202 against 8730 N m/s, grasp 247 against 17091."""
    default = sim(scripted(**events))
    literal = sim(config.apply_overrides(scripted(**events), LITERAL))
    late = default.t > 2.0
    assert default.transitions[late].sum() >= 2, "the event changes the mode"
    assert default.raw_rate_peak[late].max() < 1000.0 and default.would_stop_cycles.sum() == 0
    assert literal.raw_rate_peak[late].max() > 1000.0 and literal.would_stop_cycles.sum() > 0
    # a command within the limit passes the rate limiter unchanged: the sent torque's rate is the raw one's
    np.testing.assert_allclose(default.tau_rate_peak[late], default.raw_rate_peak[late].max(axis=1), atol=0.05)
    np.testing.assert_allclose(literal.tau_rate_peak[late], literal.raw_rate_peak[late].max(axis=1), atol=0.05)


def test_tank_pays_for_the_literal_laws_set_point_switches(sim):
    """A push ends scanning and recovery starts; under the literal law the set-points switch at once.  The
    controller-port passivity measure (tank.py, every cycle) stays within the rollout's derived tolerance (the
    sampled springs' uncovered error and the float books' rounding) with the tank on — full, or nearly empty so
    that its gates act — and with the tank off the injected energy fails it by orders of magnitude."""
    cfg = lambda over: config.apply_overrides(config.apply_overrides(
        scripted(push=(3.0, 0.5, 12.0), grasp=(4.5, 1.0, 0.06)), LITERAL), over)
    m = {}
    for name, over in {"on": {}, "off": {"tank.enabled": False}, "low": {"tank.T0": 0.15, "tank.T_min": 0.1}}.items():
        m[name] = metrics.rollout_metrics(sim(cfg(over)), cfg(over), 1e-3)
    print({k: (r["passivity"], r["passivity_tol"], r["tank_min"]) for k, r in m.items()})
    assert m["on"]["passive"] and m["low"]["passive"] and not m["off"]["passive"]
    assert m["on"]["passivity_tol"] < 1e-4 and m["off"]["passivity"] > 1000 * m["off"]["passivity_tol"]
    assert m["low"]["tank_min"] >= 0.1 - 1e-3, "the gates keep the tank at its floor"
    assert m["low"]["transitions"] >= 2


def test_neck_force_causes_on_constructed_shares(scene):
    """At the home pose, a probe–neck force over the 20 N limit: the patient's when the compliant counterfactual's
    share alone exceeds the limit (25 N with 21 N of it), the controller's when its own share does (25 N with only 2 N
    from the patient), the doctor's when the grasp pushes the probe 22 N into the neck; a crossing no single share
    explains is "combined" — 20.3 N of 19.8 N from the controller and 0.5 N from the patient, and 25 N with 10 N from
    the patient (under the earlier rule both went to the patient, the larger human share however small); nothing
    below the limit."""
    from hicjax.sim import dynamics, humans

    dec = dynamics.decouple(scene, jnp.asarray(scene.q_home), jnp.zeros(7))
    hum = humans.parked(plan.make_plan(config.Config(), scene).geometry, dec.kin)
    z_E = dec.kin.R[:, 2]
    cause = lambda f, h: tuple(bool(x) for x in rollout.neck_force_causes(dec, h, jnp.float32(f), 20.0))
    PAT, DOC, CTRL, BOTH, NONE = (tuple(i == j for j in range(4)) for i in range(5))
    assert cause(25.0, hum._replace(f_patient=jnp.float32(21.0))) == PAT
    assert cause(25.0, hum._replace(f_patient=jnp.float32(2.0))) == CTRL
    assert cause(25.0, hum._replace(f_patient=jnp.float32(2.0), f_probe=22.0 * z_E)) == DOC
    assert cause(20.3, hum._replace(f_patient=jnp.float32(0.5))) == BOTH
    assert cause(25.0, hum._replace(f_patient=jnp.float32(10.0))) == BOTH
    assert cause(15.0, hum._replace(f_patient=jnp.float32(10.0))) == NONE


def test_compliant_counterfactual_is_off_the_neck_with_the_real_probe():
    """The patient's share of a crossing comes from a perfectly compliant probe on the neck's tissue
    (humans.compliant_probe).  A neck rising into it at 0.2 m/s loads it; while the real probe is off the neck it
    is off too (no compression, no force) and at rest, so a neck coming back at 0.2 m/s meets it at that speed."""
    from hicjax.sim import humans

    st = humans.HumansState(anchor=jnp.zeros(3), grasped=jnp.bool_(False), cf_u=jnp.float32(0.0),
                            cf_v=jnp.float32(0.0), cf_n=jnp.array([0.0, 0.0, -1.0]), cf_off=jnp.int32(0))
    step = jax.jit(lambda s, on: humans.compliant_probe(s, jnp.float32(0.2), jnp.float32(3.0), jnp.float32(1000.0),
                                                        jnp.float32(5.0), 1e-3, on))
    on = st
    for _ in range(30):
        on, f_on = step(on, True)
    assert float(f_on) > 2.0 and float(on.cf_u) > 0.0, "the rising neck presses the compliant probe"
    off, f_off = step(on, False)
    assert float(f_off) == 0.0 and float(off.cf_u) == 0.0 and float(off.cf_v) == 0.0
    back, f_back = step(off, True)
    back, f_back = step(back, True)
    assert float(f_back) > 0.0 and float(back.cf_u) > 0.0, "a neck coming back meets it at its own speed"


def test_every_metric_is_the_same_for_any_stride(sim):
    """The default mix's events in one 6 s rollout (the doctor approaches, touches the elbow, grasps the probe;
    the patient pushes and leans: avoiding, contacting, recovery and guiding in turn) recorded every cycle and in
    windows of 10 (the default stride, whose compiled rollout the module shares): every metric agrees (the float
    sums to 1e-5), passivity and the tank's minimum exactly, and so do the tuning objective's every-cycle terms and
    its hard-limit events (its soft-maxima of window peaks still depend on the windows).  (Measured also at stride
    100, 2026-12-21: the metrics the same.)"""
    events = dict(approach=(1.9, 0.8, 0.02), contact=(2.8, 0.6, 30.0), push=(3.5, 0.4, 15.0), lean=(5.3, 0.6, 0.015),
                  grasp=(4.3, 0.6, 0.05))
    from hicjax.tuning.objective import objective_terms

    out, parts = {}, {}
    for stride in (1, 10):
        cfg = config.apply_overrides(scripted(**events), {"run.stride": stride})
        pl = plan.make_plan(cfg)
        tr = batch.run_batch(pl.rollout, pl.params, pl.batch(1), strategy="loop")
        tr = rollout.Trajectory(*(np.asarray(x[0]) for x in tr))
        out[stride] = metrics.rollout_metrics(tr, cfg, 1e-3)
        parts[stride] = objective_terms(tr, target_force=10.0, force_limit=20.0, scan_T=8.0, win=stride * 1e-3,
                                        settle=0.5)
    every_cycle = ("force_err", "guiding_effort", "null_leakage", "incomplete", "reading_over")
    terms = {k: (float(parts[1][0][k]), float(parts[10][0][k])) for k in every_cycle}
    terms.update({k: (float(parts[1][1][k]), float(parts[10][1][k])) for k in parts[1][1]})
    fine, coarse = out[1], out[10]
    for name, (a, b) in terms.items():  # the tuning objective's terms read from every cycle (objective.py)
        np.testing.assert_allclose(a, b, rtol=2e-5, atol=1e-9, err_msg=name)
    assert terms["null_leakage"][0] > 0 and terms["guiding_effort"][0] > 0 and terms["force_err"][0] > 0
    assert min(fine[f"time_{m}"] for m in ("avoiding", "contacting", "recovery", "guiding", "scanning")) > 0.2
    assert np.isfinite(fine["null_leakage"]) and fine["force_peak"] > 15.0
    for k in metrics.METRIC_NAMES:
        if isinstance(fine[k], float):
            np.testing.assert_allclose(coarse[k], fine[k], rtol=1e-5, atol=1e-9, err_msg=k)
        else:
            assert coarse[k] == fine[k], k
    assert coarse["passivity"] == fine["passivity"] and coarse["tank_min"] == fine["tank_min"]


def test_the_folded_record_gives_every_metric_of_the_windowed_one():
    """The record a sweep keeps (``fold``: the accumulators only, one window of the whole rollout, float sums
    compensated) against the windowed one ``hicjax run`` keeps (windows of run.stride cycles), on 8 rollouts of the
    default mix with every interaction likely.

    Exactly: the cycles' records of those rollouts (recorded every cycle; that the every-cycle and the windowed
    programs agree is test_every_metric_is_the_same_for_any_stride's) folded both ways by ``record.scan`` give the
    same counts, peaks, least values, booleans and last task progress bit for bit, and the float sums within
    float32 rounding (2e-6 relative).  The folded rollout program itself is another XLA program: its cycle rounds
    apart in the last bits (seen with XLA's legacy CPU emitters, 2026-12-25; bit-equal before), which contact
    amplifies to ~1e-4 relative in a 6 s rollout's peaks; against the exact fold its floats agree to 5e-3 (times
    to a cycle), its counts to one cycle and its booleans exactly."""
    from hicjax.core import record

    over = {"scenario.duration": DURATION, **{f"scenario.{e}.prob": 0.7 for e in config.EVENTS}}
    cfg = config.load(overrides=over)
    every, fold = plan.make_plan(config.apply_overrides(cfg, {"run.stride": 1})), plan.make_plan(cfg, fold=True)
    assert fold.spec.fold and not every.spec.fold and every.spec.stride == 1
    b, steps, stride = every.batch(8, 29), every.spec.steps, cfg.run.stride
    per_cycle = batch.run_batch(every.rollout, every.params, b, strategy="loop")  # (8, steps, ...)

    def refold(tr, **kw):
        """One rollout's every-cycle record folded again by ``record.scan`` (a cycle that replays it)."""
        replay = lambda c, k: (c, rollout.Trajectory(*(x[k] for x in tr)))
        return record.scan(replay, jnp.int32(0), steps, kw.pop("stride", steps), rollout.Trajectory, **kw)[1]

    rows = {name: metrics.batch_metrics(jax.jit(jax.vmap(lambda tr: refold(tr, **kw)))(per_cycle), cfg, fold.spec.dt)
            for name, kw in (("win", dict(stride=stride)), ("fold", dict(fold=True)))}
    tr = batch.run_batch(fold.rollout, fold.params, b, strategy="loop")
    assert all(np.shape(x)[1] == 1 for x in tr), "one window per rollout"
    assert sum(np.asarray(x[0]).nbytes for x in tr) < 2048, "a few hundred bytes per rollout"
    rows["program"] = metrics.batch_metrics(tr, cfg, fold.spec.dt)
    sums = {"scan_force_mean", "scan_force_rms_err", "scan_tracking_err", "guiding_effort", "null_leakage", "null_force_change"}
    for a, f, p in zip(rows["win"], rows["fold"], rows["program"]):
        for k in metrics.METRIC_NAMES:
            x, y, z = a[k], f[k], p[k]
            if isinstance(x, float):
                if k in sums:
                    np.testing.assert_allclose(y, x, rtol=2e-6, atol=1e-12, err_msg=k)
                else:
                    assert x == y or (np.isnan(x) and np.isnan(y)), (k, x, y)
                atol = 1.5 * fold.spec.dt if metrics.METRICS[k][0] == "s" else 1e-6  # a time: to one cycle
                np.testing.assert_allclose(z, y, rtol=5e-3, atol=atol, err_msg=k)
            elif isinstance(x, bool):
                assert x == y == z, (k, x, y, z)
            else:
                assert x == y and abs(z - y) <= 1, (k, x, y, z)
    modes_seen = {m for r in rows["win"] for m in modes.MODE_NAMES if r[f"time_{m}"] > 0}
    assert modes_seen == set(modes.MODE_NAMES), modes_seen
    for k in ("null_leakage", "null_force_change", "avoid_clearance", "contact_force"):  # (no 6 s scan completes)
        assert any(np.isfinite(r[k]) for r in rows["win"]), f"{k}: NaN in every rollout, so never compared"


def test_stiffness_law_and_external_torque_cancellation_change_the_scan(sim, quiet):
    """The paper's printed law K1 = (1−a_h)(1−a_f)(1−a_p)K1g goes soft wherever a_p ≈ 1, i.e. on the neck, and
    the scan loses its force; cancelling the measured τ_e (the printed law's −τ_e) removes the neck's reaction
    from the loop and the probe presses far harder.  Measured (grasp scenario): 2.3 N and 27 N against 9.9 N."""
    paper = sim(_with(scripted(), modes__stiffness_law="paper"))
    cancel = sim(_with(scripted(), controller__cancel_external=True))
    late = quiet.t > 2.5
    assert paper.K1[late, 2].mean() < 0.2 * quiet.K1[late, 2].mean()
    assert paper.f_z[late].mean() < 0.5 * quiet.f_z[late].mean()
    assert cancel.f_z[late].mean() > 1.5 * quiet.f_z[late].mean()



def test_metrics_of_the_undisturbed_scan(quiet):
    m = metrics.rollout_metrics(quiet, scripted(), 1e-3)
    assert not m["failed"] and m["failure"] == ""
    assert m["time_guiding"] == 0.0 and m["time_avoiding"] == 0.0 and m["link_force_peak"] == 0.0
    assert m["time_scanning"] > 4.0
    assert 0.1 < m["scan_progress"] < DURATION / config.Config().scenario.scan_T
    assert m["transitions"] >= 2  # waiting → recovery → scanning


RUN = {"run.rollouts": 4, "scenario.duration": DURATION, "run.seed": 3}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """A run directory of 4 randomized rollouts: (directory, rows, summary)."""
    out = str(tmp_path_factory.mktemp("run") / "run")
    rows, summary = experiment.run(config.load(overrides=RUN), out)
    return out, rows, summary


def test_randomized_batch_and_run_directory(tmp_path, run_dir):
    out, rows, summary = run_dir
    cfg = config.load(overrides=RUN)
    assert len(rows) == 4 and summary["failed"] == 0
    z = np.load(os.path.join(out, "trajectories.npz"))
    for i, r in enumerate(rows):  # the metrics are the recorded trajectories' (docs/metrics.md)
        assert r["force_peak"] == pytest.approx(float(z["f_z_peak"][i].max()), rel=1e-5)
        assert r["transitions"] == int(z["transitions"][i].sum())
        assert r["tau_rate_peak"] == pytest.approx(float(z["tau_rate_peak"][i].max()), rel=1e-5)
    for f in ("config.yaml", "metrics.csv", "summary.json", "rollout0.png", "histograms.png", "trajectories.npz"):
        assert os.path.getsize(os.path.join(out, f)) > 0, f
    assert json.load(open(os.path.join(out, "summary.json")))["rollouts"] == 4
    with pytest.raises(FileExistsError):
        experiment.run(cfg, out)
    # hicjax render replays the recorded states (a stand-in renderer here; the real one: test_render_gif)
    seen = []
    fake = lambda qpos, mocap_pos: (seen.append(np.array(qpos)), np.full((24, 32, 3), 90, np.uint8))[1]
    gif = str(tmp_path / "r1.gif")
    n = render.render(out, 1, gif, fps=10.0, renderer=fake)
    z = np.load(os.path.join(out, "trajectories.npz"))
    rows = render.frame_rows(z["t"][1], 10.0)
    assert n == len(seen) == len(rows) == 60, "6 s at 10 frames per second"
    np.testing.assert_array_equal(np.stack(seen), z["qpos"][1][rows])
    assert np.ptp(z["qpos"][1][:, :7], axis=0).max() > 0.05, "the arm moves in the recording"
    from PIL import Image
    with Image.open(gif) as im:
        assert im.n_frames == 60
    with pytest.raises(ValueError, match="rollouts 0..3"):
        render.render(out, 4, gif, renderer=fake)


def test_the_books_close_and_a_2_mJ_unbooked_injection_fails_every_rollout(run_dir, sim, experiment2):
    """The passivity check is an exact balance (tank.settle): the port measure minus the sampled springs' exact net
    energy S(t) is float rounding in every cycle, and its running bound is far below a millijoule — in the 4
    randomized rollouts of the run directory and in experiment 2's avoiding and touch (the earlier tolerance summed
    an upper bound of the hold's error per step: 38–95 µJ, and 41 mJ in one H100 rollout with a joint in its limit
    zone).  So 2 mJ that no book holds, added from mid-rollout to the recorded residual as an unbooked injection
    would add it, fails each of them; with the tank off, or the printed law's −τ̂_e cancellation (unpaid by design),
    the residual itself fails.  (The joint-limit zone's booking: tests/test_controller.py.)"""
    out, rows, _ = run_dir
    z = np.load(os.path.join(out, "trajectories.npz"))
    cfg = config.load(overrides=RUN)
    trajs = [rollout.Trajectory(*(z[f][i] for f in rollout.Trajectory._fields)) for i in range(len(rows))]
    trajs += [experiment2[k][0] for k in ("default", "still_and_stiff")]
    for tr in trajs:
        m = metrics.rollout_metrics(tr, cfg, 1e-3)
        assert m["passive"] and m["books_closed"] and m["passivity_tol"] < 2e-4, m["passivity_tol"]
        assert m["passivity_sampling"] < 1e-6, "the damping's kept share covers the zero-order hold"
        late = np.arange(len(tr.t)) >= len(tr.t) // 2
        leak = lambda x: np.where(late, x + 2e-3, x)
        bad = tr._replace(passivity=leak(tr.passivity), passivity_residual=leak(tr.passivity_residual),
                          passivity_over=leak(tr.passivity_over), books_gap=leak(tr.books_gap))
        m_bad = metrics.rollout_metrics(bad, cfg, 1e-3)
        assert not m_bad["passive"] and not m_bad["books_closed"]
    events = scripted(push=(3.0, 0.5, 12.0), grasp=(4.5, 1.0, 0.06))
    for over in ({"tank.enabled": False}, {"controller.cancel_external": True}):
        c = config.apply_overrides(config.apply_overrides(events, LITERAL), over)
        m = metrics.rollout_metrics(sim(c), c, 1e-3)
        assert not m["passive"] and m["passivity_residual"] > 100 * m["passivity_tol"], (over, m["passivity_residual"])


def test_render_gif(tmp_path, run_dir):
    """`hicjax render` with MuJoCo's offscreen renderer (OSMesa on a CPU: .ci/run provides it), in a child
    process because the GL backend is fixed when mujoco is imported."""
    import subprocess
    import sys

    gif = str(tmp_path / "r0.gif")
    p = subprocess.run([sys.executable, "-m", "hicjax.cli", "render", run_dir[0], "--rollout", "0", "--fps", "2",
                        "--out", gif], capture_output=True, text=True, timeout=300)
    if p.returncode == 2 and "offscreen rendering failed" in p.stderr:
        pytest.skip(p.stderr.strip().splitlines()[-1])
    assert p.returncode == 0, p.stderr
    from PIL import Image
    with Image.open(gif) as im:
        assert im.n_frames == 12
        frame = np.asarray(im.convert("RGB"))
    assert frame[20:].std() > 5.0, "a rendered scene, not a blank image"


def test_failed_rollout_is_flagged_not_raised(quiet):
    bad = quiet._replace(nonfinite_t=np.where(quiet.t >= 1.0, quiet.t, np.inf))
    m = metrics.rollout_metrics(bad, scripted(), 1e-3)
    assert m["failed"] and m["failure"].startswith("NaN/inf state at t = 1.0")
    assert np.isnan(m["scan_force_mean"])


def test_the_collision_reflex_is_a_stop_on_the_robots_own_estimate():
    """rollout._stop_causes: a joint torque estimate over its threshold or one base-frame force component over the
    Cartesian threshold is a reflex stop, a force whose magnitude alone is over it is not (franka's reflex checks
    each component); the torque rate and the lost commands are their own causes."""
    from types import SimpleNamespace

    quiet_rate, none = jnp.zeros(7), SimpleNamespace(misses=jnp.int32(0))
    causes = lambda rate=quiet_rate, sent=none, tau=0.5, force=0.5: tuple(bool(x) for x in rollout._stop_causes(
        rate, sent, jnp.full(7, tau).at[3].set(tau), jnp.float32(force)))
    assert causes() == (False, False, False)
    assert causes(tau=1.2) == (False, False, True) and causes(force=1.01) == (False, False, True)
    assert causes(rate=quiet_rate.at[2].set(1500.0)) == (True, False, False)
    assert causes(sent=SimpleNamespace(misses=jnp.int32(20))) == (False, True, False)
    F = rollout._external_force(jnp.eye(6, 7), jnp.array([15.0, 15.0, 0, 0, 0, 0, 0]))
    assert float(jnp.max(jnp.abs(F))) < 20.0 < float(jnp.linalg.norm(F)), "21 N by magnitude, 15 N per component"


def test_robot_interface_metrics_on_a_constructed_record(quiet):
    """would_stop, its time and joint, joint-velocity and reflex excursions, ISO margins: values planted in the
    quiet scan's every-cycle record (windows of 10 ms) come out as constructed; a failed rollout keeps its
    events."""
    n = len(quiet.t)
    at = lambda i, v, empty=0.0: np.where(np.arange(n) == i, v, empty)
    raw = np.zeros_like(quiet.raw_rate_peak)
    raw[250, 3], raw[251, 5] = 1500.0, 1200.0  # windows at 2.50 s and 2.51 s, joints 4 and 6
    tr = quiet._replace(raw_rate_peak=raw, would_stop_cycles=at(250, 2) + at(251, 1),
                        stop_t=np.minimum(at(250, 2.5031, np.inf), at(251, 2.5102, np.inf)),
                        dq_ratio_peak=np.where((np.arange(n) >= 10) & (np.arange(n) < 13), 3.0 / 2.61, 0.1),
                        dq_over_cycles=np.where((np.arange(n) >= 10) & (np.arange(n) < 13), 10, 0),
                        reflex_tau_peak=at(40, 1.5), reflex_tau_cycles=at(40, 4),
                        f_ext_peak=np.where(np.arange(n) < 5, 30.0, 0.0), f_ext_axis_peak=np.where(np.arange(n) < 5, 25.0, 0.0),
                        reflex_force_cycles=np.where(np.arange(n) < 5, 10, 0), link_force_peak=at(7, 150.0),
                        stop_cause_cycles=np.stack([at(250, 2) + at(251, 1), at(0, 0), at(40, 4)], axis=1))
    m = metrics.rollout_metrics(tr, scripted(), 1e-3)
    assert m["would_stop"] and m["would_stop_cycles"] == 3 and m["raw_rate_peak"] == 1500.0
    assert m["would_stop_time"] == pytest.approx(2.5031) and m["would_stop_joint"] == 4
    assert m["dq_ratio_peak"] == pytest.approx(3.0 / 2.61) and m["dq_over_time"] == pytest.approx(0.03)
    assert m["reflex_tau_ratio_peak"] == pytest.approx(1.5) and m["reflex_tau_time"] == pytest.approx(0.004)
    assert m["reflex_force_peak"] == 25.0 and m["reflex_force_time"] == pytest.approx(0.05)
    assert m["reflex_force_norm_peak"] == 30.0
    assert m["stop_rate"] and not m["stop_lost"] and m["stop_reflex"], "each cause from its own column"
    assert m["iso_hand_margin"] == pytest.approx(-10.0), "150 N on a hand: 10 N over ISO/TS 15066's 140 N"
    quiet_m = metrics.rollout_metrics(quiet, scripted(), 1e-3)
    assert not quiet_m["would_stop"] and np.isnan(quiet_m["would_stop_time"]) and quiet_m["dq_over_time"] == 0.0
    failed = tr._replace(limit_t=np.where(quiet.t > 3.0, quiet.t, np.inf))
    mf = metrics.rollout_metrics(failed, scripted(), 1e-3)
    assert mf["failed"] and mf["would_stop"] and mf["would_stop_joint"] == 4, "events are kept when a rollout fails"
    assert mf["failure"].startswith("joint limit at t = 3.0") and np.isnan(mf["scan_force_mean"])


def test_the_tuning_objective_counts_the_necks_force_not_the_reading(quiet):
    """objective.py: the hard force limit is the probe–neck contact force's; a push the F/T sensor reads while the
    neck does not feel it (the reading alone over 20 N) is the separate, reported term reading_over and crosses no
    hard limit (before 2026-12-22 the reading itself was the limit: 305 of 780 reading crossings of an H100 run were
    the reading alone)."""
    from hicjax.tuning.objective import objective_terms

    terms = lambda tr: objective_terms(tr, target_force=10.0, force_limit=20.0, scan_T=8.0, win=0.01, settle=0.5)
    reading = quiet._replace(f_z_peak=np.where((quiet.t > 3.0) & (quiet.t < 3.2), 26.0, quiet.f_z_peak),
                             reading_over_cycles=np.where((quiet.t > 3.0) & (quiet.t < 3.2), 10, 0))
    t_r, ev_r = terms(reading)
    t_q, _ = terms(quiet)
    assert float(ev_r["ev_force"]) == 0.0 and float(t_r["over_force"]) == pytest.approx(float(t_q["over_force"]))
    assert float(t_r["reading_over"]) == pytest.approx(0.2 / 0.1, rel=0.06)
    neck = quiet._replace(neck_f_peak=np.where((quiet.t > 3.0) & (quiet.t < 3.2), 26.0, quiet.neck_f_peak),
                          neck_over_cycles=np.where(((quiet.t > 3.0) & (quiet.t < 3.2))[:, None], [0, 0, 10, 0], 0))
    t_n, ev_n = terms(neck)
    assert float(ev_n["ev_force"]) == 1.0 and float(t_n["over_force"]) > 1.5


def test_leak_subtracts_the_static_yield_only_where_the_axis_is_stiff():
    """rollout.leak: on stiff axes the TCP error beyond the static yield F/K; on an axis softened far below its goal
    (a sneeze's 35 N on K1z ≈ 1 N/m, the probe 2 cm off: it never reaches its static yield, which the old
    ‖p̃ − F/max(K, 1)‖ read as 35 m) the whole error counts; between a quarter and a half of the goal the yield's
    weight ramps linearly (0.2 at 0.3, 0.5 at 0.375, 0 at 0.2), and the derivatives in K are finite, at K = 0 too
    (hard switching's zero)."""
    K1g = jnp.array([1500.0, 1500.0, 1500.0, 40.0, 40.0, 40.0])
    F1 = jnp.array([3.0, -1.5, 35.0, 0.1, 0.0, 0.0])
    delta = jnp.array([0.002, -0.001, 0.004])
    err = lambda K: jnp.concatenate([F1[:3] / K[:3] + delta, jnp.array([0.3, 0.0, 0.0])])  # rotation never counts
    assert float(rollout.leak(err(K1g), F1, K1g, K1g)) == pytest.approx(float(jnp.linalg.norm(delta)), rel=1e-5)
    soft = K1g.at[2].set(1.0)
    e = err(K1g).at[2].set(0.02)
    assert float(jnp.linalg.norm(e[:3] - F1[:3] / jnp.maximum(soft[:3], 1.0))) > 34.0  # the old form
    expect = jnp.linalg.norm(jnp.array([delta[0], delta[1], 0.02]))
    assert float(rollout.leak(e, F1, soft, K1g)) == pytest.approx(float(expect), rel=1e-5)
    for share, w in ((0.2, 0.0), (0.3, 0.2), (0.375, 0.5), (0.6, 1.0)):
        K = K1g.at[2].set(share * 1500.0)
        ez = float(F1[2] / K[2] + delta[2])
        expect = jnp.linalg.norm(jnp.array([delta[0], delta[1], ez - w * float(F1[2] / max(K[2], 375.0))]))
        assert float(rollout.leak(err(K), F1, K, K1g)) == pytest.approx(float(expect), rel=1e-5), share
    for kz in (0.0, 0.375 * 1500.0):
        f = lambda k: rollout.leak(e, F1, K1g.at[2].set(k), K1g)
        g = jax.grad(f)(jnp.float32(kz))
        _, t = jax.jvp(f, (jnp.float32(kz),), (jnp.float32(1.0),))
        assert np.isfinite(float(g)) and np.isfinite(float(t)), kz
    assert float(jax.grad(lambda k: rollout.leak(e, F1, K1g.at[2].set(k), K1g))(jnp.float32(562.5))) != 0.0


def test_null_leakage_and_force_change_on_constructed_events(quiet):
    """A contacting event whose leak peaks 3 mm over a scanning mean of 1 mm scores 2 mm, and its true ᴱf_z
    range [6, 13] N about a scanning mean of 10 N a change of 4 N; without null-space event cycles both are NaN
    (the grasp's reach, hold and leave are left out in the record: rollout._masked)."""
    n = len(quiet.t)
    event = (np.arange(n) >= 300) & (np.arange(n) < 320)
    modes_ = np.zeros((n, 6), np.int32)
    modes_[:, modes.SCANNING] = np.where(event, 0, 10)
    modes_[:, modes.CONTACTING] = np.where(event, 10, 0)
    tr = quiet._replace(mode_cycles=modes_, null_cycles=np.where(event, 10, 0), scan_leak=np.where(event, 0.0, 0.01),
                        null_leak_peak=np.where(event, 3e-3, -np.inf), scan_true_f=np.where(event, 0.0, 100.0),
                        null_f_peak=np.where(event, 13.0, -np.inf), null_f_least=np.where(event, 6.0, np.inf))
    m = metrics.rollout_metrics(tr, scripted(), 1e-3)
    assert m["null_leakage"] == pytest.approx(2e-3) and m["null_force_change"] == pytest.approx(4.0)
    assert m["time_contacting"] == pytest.approx(0.2)
    none = metrics.rollout_metrics(tr._replace(null_cycles=np.zeros(n, np.int32)), scripted(), 1e-3)
    assert np.isnan(none["null_leakage"]) and np.isnan(none["null_force_change"])


def test_config_errors():
    with pytest.raises(config.ConfigError, match="did you mean controller.K2g"):
        config.load(overrides={"controller.K2": 3.0})
    with pytest.raises(config.ConfigError, match="expected a number"):
        config.load(overrides={"factors.f_0": "high"})
    with pytest.raises(config.ConfigError, match="must be > 0"):
        config.load(overrides={"factors.r_h": 0.0})
    with pytest.raises(config.ConfigError, match="does not exist"):
        config.load("/no/such/config.yaml")
    with pytest.raises(config.ConfigError, match="one of"):
        config.load(overrides={"modes.stiffness_law": "literal"})


EXP1 = os.path.join(os.path.dirname(__file__), "..", "configs", "experiment1.yaml")


@pytest.fixture(scope="module")
def exp1(tmp_path_factory):
    """configs/experiment1.yaml as `hicjax run` does it: (config, Trajectory of its one rollout)."""
    cfg = config.load(EXP1)
    out = tmp_path_factory.mktemp("exp1") / "run"
    experiment.run(cfg, str(out))
    z = np.load(out / "trajectories.npz")
    return cfg, rollout.Trajectory(*(z[k][0] for k in rollout.Trajectory._fields))


@pytest.fixture(scope="module")
def exp1_literal(scene):
    """Experiment 1 with the paper's literal law (LITERAL), as the NumPy reference implements it (same compile)."""
    cfg = config.load(EXP1, LITERAL)
    pl = plan.make_plan(cfg, scene)
    tr = batch.run_batch(pl.rollout, pl.params, pl.batch(1), strategy="loop")
    return cfg, rollout.Trajectory(*(x[0] for x in tr))


def test_experiment1_start_matches_the_numpy_reference(scene, exp1_literal):
    """The first 1.1 s of experiment 1 (waiting, then recovery's min-jerk toward the neck, before the
    probe touches it) with hicjax.control.reference' float64 NumPy law and its own waiting/min-jerk on native
    MuJoCo, from the same start and scan path: the JAX/MJX trajectory (float32, with sensor noise in the
    factors) follows it to 1e-4 rad and 0.02 N m (recorded every 10 ms; measured 2.3e-6 rad, 3.5e-4 N m)."""
    import mujoco

    from hicjax.control import reference

    cfg, tr = exp1_literal
    pl = plan.make_plan(cfg, scene)
    geo = pl.geometry
    depth = stiffness.design_depth(cfg.scenario.target_force, geo.neck_k, factors.factor_params(cfg),
                                  cfg.controller.K1g[2], cfg.scenario.force_limit)  # as the rollout places it
    assert cfg.scenario.path_depth == 0.0
    sc = scenario.at_depth(batch.take(pl.batch(1), 0)[0], depth)
    neck_p, neck_R = np.asarray(geo.patient_p, float), np.asarray(geo.patient_R, float)
    d0 = mujoco.MjData(scene.mj)
    d0.qpos[:] = np.asarray(hicjax.init_data(scene).qpos)
    d0.mocap_pos[:] = tr.mocap_pos[0]
    d0.mocap_quat[scene.ids.patient_mocap] = np.asarray(geo.patient_quat)
    steps = 1100
    K1, K2 = np.asarray(cfg.controller.K1g, float), float(cfg.controller.K2g)
    q_ref, tau_ref = reference.wait_then_recover(
        scene.mj, scene.ids.tcp_site, d0, steps, K1, K2, known_at=float(sc.path.known_at), T_rec=cfg.modes.T_rec,
        p_target=neck_p + neck_R @ np.asarray(sc.path.p[0], float), R_target=neck_R @ np.asarray(sc.path.R, float))
    k = np.arange(9, steps, 10)  # the cycle each recorded window ends with
    w = k // 10
    assert set(tr.mode[w]) == {modes.WAITING, modes.RECOVERY} and tr.f_z_peak[w[1:]].max() < 0.5, "no contact yet"
    dq, dtau = np.abs(q_ref[k] - tr.qpos[w, :7]).max(), np.abs(tau_ref[k] - tr.tau[w]).max()
    print(f"experiment 1, first 1.1 s: max |Δq| {dq:.2e} rad, max |Δτ| {dtau:.2e} N m")
    assert np.abs(q_ref[-1] - q_ref[0]).max() > 0.05, "the arm moves toward the neck"
    assert dq < 1e-4 and dtau < 0.02


def test_experiment1_follows_the_papers_narrative(exp1):
    """configs/experiment1.yaml, one rollout: the mode sequence of the paper's experiment 1 and its
    steady-scanning numbers (ᴱf_z ≈ 10 N within 7-13 N, ‖x̃1‖ ≤ 0.04 m, a_f ≤ 0.3)."""
    _, tr = exp1
    seq = [int(tr.mode[0])] + [int(m) for a, m in zip(tr.mode[:-1], tr.mode[1:]) if m != a]
    order = [modes.WAITING, modes.RECOVERY, modes.SCANNING, modes.GUIDING, modes.SCANNING]
    it = iter(seq)
    assert all(any(m == o for m in it) for o in order), [modes.MODE_NAMES[m] for m in seq]
    assert modes.GUIDING in mode_at(tr, 7.2, 8.8)
    assert modes.RECOVERY in mode_at(tr, 10.5, 12.0), "the head turn loses the contact"
    # the sneeze at 13 s (12 mm up and back in 0.2 s) throws the probe off the neck: recovery, then scanning
    assert modes.RECOVERY in mode_at(tr, 13.0, 14.5)
    steady = tr.t > 14.8
    assert set(int(m) for m in tr.mode[steady]) == {modes.SCANNING}
    assert 7.0 <= tr.f_z[steady].mean() <= 13.0
    assert np.linalg.norm(tr.x1_err[steady, :3], axis=1).max() <= 0.04
    assert np.percentile(tr.a[steady, 2], 95) <= 0.3
    push = (tr.t > 5.0) & (tr.t < 5.5)
    assert tr.a[push, 2].max() > 0.8, "the patient's push shows as a peak of a_f"
