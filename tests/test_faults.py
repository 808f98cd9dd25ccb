"""Faults a real setup meets (hicjax.sim.faults): the schedule drawn per rollout, each fault's effect where it is
applied (the F/T driver, the robot interface, the camera, the observer's torque), and in one short rollout
paired with the same scenario without faults: identical until the first fault, each drawn episode recorded
exactly when it is on, the torque held on a lost command."""

from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hicjax.control import robot
from hicjax.core import config
from hicjax.core.config import ConfigError, FAULT_EPISODES_MAX
from hicjax.core.signals import Faults, Signals
from hicjax.cycle import plan
from hicjax.cycle.rollout import FAULT_FLAGS
from hicjax.sim import faults, sensing

DT = 1e-3


def _params(**over) -> faults.FaultParams:
    cfg = config.load(None, {f"faults.{k}": v for k, v in over.items()})
    return faults.FaultParams(**{k: plan.as_float(getattr(cfg.faults, k)) for k in faults.FaultParams._fields})


def _quiet(**over) -> Faults:
    z = jnp.zeros((), bool)
    base = dict(ft_dropout=z, ft_zero=z, ft_bias=jnp.zeros(6), ft_spike=z, cmd_lost=z, cam_loss=z, cam_late=z, cam_ghost=z,
                tau_offset=jnp.zeros(7))
    return Faults(**{**base, **over})


@pytest.mark.quick
def test_episodes_are_poisson_with_the_rate_inside_the_horizon_and_their_durations():
    """4,000 draws of a 12 s rollout at 3 dropouts/min: 0.6 episodes per rollout on average (Poisson: variance
    = mean), onsets in its 12,000 cycles, durations in the configured [5, 200] ms in whole cycles; a spike lasts
    one cycle; rates 0 draw none."""
    fp = _params(ft_dropout_rate=3.0, ft_spike_rate=6.0)
    draw = jax.jit(jax.vmap(lambda k: faults.draw(k, fp, 12.0, DT)))
    s = draw(jax.random.split(jax.random.PRNGKey(0), 4000))
    i, j = faults.KINDS.index("ft_dropout"), faults.KINDS.index("ft_spike")
    dur = np.asarray(s.k1 - s.k0)
    count = (dur[:, i] > 0).sum(axis=1)
    assert count.mean() == pytest.approx(0.6, abs=0.04) and count.var() == pytest.approx(0.6, abs=0.06)
    on = dur[:, i] > 0
    assert dur[:, i][on].min() >= 5 and dur[:, i][on].max() <= 200
    assert np.asarray(s.k0).min() >= 0 and np.asarray(s.k0).max() < 12_000
    np.testing.assert_array_equal(dur[:, j][dur[:, j] > 0], 1)
    none = jax.vmap(lambda k: faults.draw(k, _params(), 12.0, DT))(jax.random.split(jax.random.PRNGKey(1), 50))
    assert np.all(np.asarray(none.k1 - none.k0) == 0)


@pytest.mark.quick
def test_a_rate_that_would_overflow_the_episodes_a_rollout_holds_is_refused():
    with pytest.raises(ConfigError, match="faults.ft_spike_rate"):
        config.load(None, {"faults.ft_spike_rate": 60.0, "scenario.duration": 12.0})
    with pytest.raises(ConfigError, match="low 0.3 is above high 0.1"):
        config.load(None, {"faults.cam_loss_duration": [0.3, 0.1]})
    with pytest.raises(ConfigError, match="faults.cam_late_extra 0.6 s is above the 0.5 s"):
        config.load(None, {"faults.cam_late_extra": 0.6})
    config.load(None, {"faults.ft_spike_rate": 6.0})  # 1.2 expected in 12 s: P(more than 8) ≈ 1e-6


@pytest.mark.quick
def test_the_ft_driver_freezes_or_zeroes_a_dropout_saturates_and_adds_drift_and_spikes():
    w = jnp.array([3.0, -40.0, 12.0, 0.1, 0.2, 0.3])
    held = jnp.array([1.0, 2.0, 9.0, 0.0, 0.0, 0.0])
    t = jnp.zeros((), bool)
    np.testing.assert_array_equal(faults.ft_faulty(w, held, _quiet(), jnp.asarray(0.0)), w)
    np.testing.assert_array_equal(faults.ft_faulty(w, held, _quiet(ft_dropout=~t), jnp.asarray(0.0)), held)
    np.testing.assert_array_equal(faults.ft_faulty(w, held, _quiet(ft_dropout=~t, ft_zero=~t), jnp.asarray(0.0)),
                                  jnp.zeros(6))
    np.testing.assert_allclose(faults.ft_faulty(w, held, _quiet(), jnp.asarray(35.0)),
                               [3.0, -35.0, 12.0, 0.1, 0.2, 0.3], rtol=1e-6)
    bias = jnp.array([0.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(faults.ft_faulty(w, held, _quiet(ft_bias=bias), jnp.asarray(0.0)), w + bias)
    # the drift of a schedule grows linearly in time at ft_drift N/min along its unit direction
    s = faults.draw(jax.random.PRNGKey(3), _params(ft_drift=0.6), 12.0, DT)
    f = faults._signal(s, _params(ft_drift=0.6), jax.random.PRNGKey(4), jnp.int32(6000), jnp.asarray(6.0))
    assert float(jnp.linalg.norm(f.ft_bias[:3])) == pytest.approx(0.06, rel=1e-5)  # 0.6 N/min × 0.1 min


@pytest.mark.quick
def test_a_lost_command_holds_the_last_torque_and_twenty_in_a_row_stop_the_robot():
    """Franka's interface holds the last torque it received; the next command that arrives is rate-checked
    against the last that did; the 20th lost command in a row is a stop (communication_constraints_violation)."""
    from hicjax.cycle.rollout import _stop_causes

    _stops = lambda rate, sent: bool(_stop_causes(rate, sent, jnp.zeros(7), jnp.zeros(()))[1])  # lost commands

    rp = robot.RobotParams(rate_limit=jnp.asarray(1.0), tau_rate_max=jnp.asarray(999.999),
                           dq_max=jnp.full(7, 2.0), reflex_tau=jnp.full(7, 20.0), reflex_force=jnp.asarray(20.0))
    ctx = SimpleNamespace(dt=DT, tau_max=jnp.full(7, 87.0))
    sp = SimpleNamespace(robot=rp)
    g = jnp.full(7, 2.0)
    state = robot.RobotState(tau=g + 0.5, tau_d=jnp.full(7, 0.5), tau_d_raw=jnp.full(7, 0.5), misses=jnp.int32(0))
    def one(st, raw, lost):
        new, sig = robot.step(ctx, st, sp, Signals(k=jnp.int32(1), t=jnp.asarray(0.0), key=None, sc=None, model=None,
                                                   dec=SimpleNamespace(kin=SimpleNamespace(g=g)), tau_raw=raw,
                                                   fault=_quiet(cmd_lost=lost)))
        return new, sig.sent
    step = jax.jit(one)
    raw = g + 0.6
    for n in range(1, 21):
        new, sent = step(state, raw + 0.01 * n, jnp.asarray(True))
        np.testing.assert_array_equal(sent.tau, state.tau)
        assert int(sent.misses) == n and _stops(sent.raw_rate, sent) == (n >= 20)
        np.testing.assert_array_equal(new.tau_d_raw, state.tau_d_raw)
        state = new
    new, sent = step(state, raw, jnp.asarray(False))
    assert int(sent.misses) == 0 and int(new.misses) == 0
    np.testing.assert_allclose(sent.raw_rate, 0.1 / DT, rtol=1e-4)  # 0.6 − 0.5 N m against the last delivered


@pytest.mark.quick
def test_a_camera_outage_delivers_no_new_frame_and_a_ghost_is_reported_near():
    step = jax.jit(lambda cam, v, k, lost: sensing.camera_step(cam, v, k, jax.random.PRNGKey(0), jnp.float32(0.0),
                                                               33, 20, lost))
    cam = sensing.camera_init(jnp.zeros(5), sensing.camera_slots(33, 20, DT))
    held = []
    for k in range(200):
        cam = step(cam, jnp.full(5, float(k)), jnp.int32(k), jnp.asarray(30 <= k < 120))
        held.append(float(cam.held[0]))
    held = np.array(held)
    # frames sampled at 33, 66, 99 fall in the outage: frame 0 stays until frame 132 arrives at 152
    assert np.all(held[:152] == 0.0) and held[152] == 132.0


@pytest.fixture(scope="module")
def paired_rollouts():
    """One 0.4 s rollout (stride 1) of a scenario with every fault at a high rate, and the same scenario, model
    and sensor noise without faults: one compile (the rates are traced)."""
    over = {"scenario.duration": 0.4, "run.stride": 1, "scenario.randomize_model": False}
    cfg = config.load(None, over)
    rates = {"faults.ft_dropout_rate": 300.0, "faults.ft_dropout_duration": [0.01, 0.03],
             "faults.ft_spike_rate": 300.0, "faults.cmd_burst_rate": 300.0, "faults.cmd_burst_duration": [0.003, 0.01],
             "faults.cam_loss_rate": 300.0, "faults.cam_loss_duration": [0.05, 0.1], "faults.cam_ghost_rate": 300.0,
             "faults.cam_ghost_duration": [0.05, 0.1], "faults.cam_late_rate": 300.0, "faults.cam_late_duration": [0.05, 0.1], "faults.tau_noise": 0.2, "faults.tau_bias": 0.5,
             "faults.ft_drift": 30.0}
    pl = plan.make_plan(cfg)
    sp_faulty = plan.study_params(config.load(None, {**over, **rates}), pl.scene)
    b = pl.batch(1, 4)  # a seed whose schedule has every windowed fault, the first dropout at cycle 68
    sc, var, key = jax.tree_util.tree_map(lambda x: x[0], (b.scenarios, b.variations, b.keys))
    run = jax.jit(pl.rollout)
    sp_dropout = plan.study_params(config.load(None, {**over, **{k: v for k, v in rates.items()
                                                                 if k.startswith("faults.ft_dropout")}}), pl.scene)
    _, clean = run(pl.params, sc, var, key)
    _, faulty = run(sp_faulty, sc, var, key)
    _, dropout = run(sp_dropout, sc, var, key)
    sched = faults.draw(jax.random.split(faults.fault_key(key))[0], sp_faulty.faults, pl.spec.steps * pl.spec.dt,
                        pl.spec.dt)
    return pl, clean, faulty, dropout, sched


def test_each_drawn_episode_is_recorded_exactly_when_it_is_on_and_nothing_changes_before_the_first(paired_rollouts):
    pl, clean, faulty, dropout, s = paired_rollouts
    t = np.asarray(faulty.t)
    cyc = np.arange(len(t))  # stride 1: one record per cycle
    rec = np.asarray(faulty.fault_cycles)
    assert np.all(np.asarray(clean.fault_cycles) == 0)
    for col, name in enumerate(FAULT_FLAGS):
        if name == "cmd_lost":
            kind = "cmd_burst"
        else:
            kind = name
        i = faults.KINDS.index(kind)
        k0, k1 = np.asarray(s.k0[i]), np.asarray(s.k1[i])
        expect = np.any((k0[None, :] <= cyc[:, None]) & (cyc[:, None] < k1[None, :]), axis=1)
        np.testing.assert_array_equal(rec[:, col] > 0, expect, err_msg=name)
        assert expect.any(), f"the constructed rates draw at least one {name} episode in 0.4 s"
    # a dropout alone: the same rollout bit for bit until its first episode, the F/T reading frozen or zero in it
    i = faults.KINDS.index("ft_dropout")
    first = np.min(np.where(np.asarray(s.k1[i]) > np.asarray(s.k0[i]), np.asarray(s.k0[i]), len(t)))
    before = cyc < first
    for name in ("f_z", "tau", "qpos", "p"):
        a, b = np.asarray(getattr(clean, name)), np.asarray(getattr(dropout, name))
        np.testing.assert_array_equal(a[before], b[before], err_msg=name)
    assert np.asarray(clean.f_z)[first] != np.asarray(dropout.f_z)[first], "the reading changes at the first cycle"


def test_a_lost_command_holds_the_torque_in_the_rollout(paired_rollouts):
    pl, clean, faulty, dropout, s = paired_rollouts
    lost = np.asarray(faulty.fault_cycles)[:, FAULT_FLAGS.index("cmd_lost")] > 0
    rate = np.asarray(faulty.tau_rate_peak)  # stride 1: |Δτ_d| / dt of the user command the robot holds
    assert lost[1:].sum() >= 3, "the constructed bursts lose commands"
    np.testing.assert_array_equal(rate[1:][lost[1:]], 0.0)
    assert np.all(rate[1:][~lost[1:]] > 0.0), "between them the command moves"
    assert np.all(np.isfinite(np.asarray(faulty.tau)))


def test_the_figure_and_the_render_caption_show_the_faults(paired_rollouts, tmp_path):
    """The rollout figure gains a row of the faults' windows only where there are faults; hicjax render's and
    view's caption names the faults on in a frame's window; the metrics count their time and the longest run of
    lost commands."""
    from hicjax.replay import caption
    from hicjax.study import metrics, plots

    pl, clean, faulty, dropout, s = paired_rollouts
    fc = np.asarray(faulty.fault_cycles)
    k = int(np.flatnonzero(fc[:, FAULT_FLAGS.index("cam_ghost")])[0])
    assert "FAULT: " in caption(0.1, 1, 10.0, fc[k]) and "cam ghost" in caption(0.1, 1, 10.0, fc[k])
    assert "FAULT" not in caption(0.1, 1, 10.0, np.zeros(len(FAULT_FLAGS)))
    import matplotlib.pyplot as plt
    sizes = {}
    for name, tr in (("clean", clean), ("faulty", faulty)):
        plots.rollout_figure(tr, str(tmp_path / f"{name}.png"))
        sizes[name] = plt.imread(str(tmp_path / f"{name}.png")).shape[0]
    assert sizes["faulty"] > sizes["clean"], "one more row"
    cfg = config.load(None, {"scenario.duration": 0.4})
    m = metrics.rollout_metrics(faulty, cfg, pl.spec.dt)
    i = faults.KINDS.index("cmd_burst")
    longest = int(np.max(np.asarray(s.k1[i] - s.k0[i])))
    assert m["command_lost_run"] >= longest and m["fault_cam_loss_time"] == pytest.approx(
        fc[:, FAULT_FLAGS.index("cam_loss")].sum() * pl.spec.dt)
    assert metrics.rollout_metrics(clean, cfg, pl.spec.dt)["command_lost_run"] == 0
