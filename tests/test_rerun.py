"""scripts/rerun_rollouts.py: a rerun rollout is the sweep's rollout of the same index (the same scenario, model
variation and noise key), and the rollouts a table picks out are the ones its condition names."""

import importlib.util
import os

import jax
import numpy as np
import pytest

from hicjax.core import config
from hicjax.core.helpers import write_csv
from hicjax.cycle.plan import make_plan

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.fixture(scope="module")
def rerun():
    spec = importlib.util.spec_from_file_location("rerun_rollouts", os.path.join(HERE, "..", "scripts",
                                                                                  "rerun_rollouts.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_rerun_rollout_is_the_sweeps_rollout_of_that_index(rerun):
    pl = make_plan(config.load(overrides={"scenario.duration": 1.0}))
    whole = pl.batch(6, seed=20261226)
    picked = rerun.chosen(pl, 20261226, [4, 1])
    for j, i in enumerate((4, 1)):
        for a, b in zip(jax.tree_util.tree_leaves(picked), jax.tree_util.tree_leaves(whole)):
            np.testing.assert_array_equal(np.asarray(a)[j], np.asarray(b)[i])


def test_rollouts_are_picked_by_a_tables_condition(rerun, tmp_path):
    path = tmp_path / "rollouts.csv"
    rows = [dict(variant=v, rollout=i, x=x) for v, xs in (("a", [0.0, 2.0, "", 5.0]), ("b", [3.0, 0.0, 1.0, 0.0]))
            for i, x in enumerate(xs)]
    write_csv(str(path), rows, ["variant", "rollout", "x"])
    assert rerun.indices(f"{path}@a:x>1") == [1, 3], "a blank cell is no event"
    assert rerun.indices(f"{path}@b:x>0.5") == [0, 2]
    assert rerun.indices(f"{path}:x>2.5") == [0, 3], "every variant's rows without @"
    assert rerun.indices(f"{path}:x>0.5") == [0, 1, 2, 3], "a rollout once however many variants pick it"
    assert rerun.indices("7,3,7") == [3, 7], "in index order, once each"
    assert rerun.indices(f"{path}:x>2.5") == rerun.indices(f"{tmp_path}/./rollouts.csv:x>2.5")
    with pytest.raises(SystemExit, match="no column 'y'"):
        rerun.indices(f"{path}@a:y>0")


def test_a_trace_is_the_cycles_around_the_neck_force_peak(rerun):
    """A constructed per-cycle record: the trace holds the window around the largest neck force, clipped at the
    rollout's ends, with each cycle's own time, forces and mode name."""
    from types import SimpleNamespace

    f = np.array([[0.0, 0.0, 23.3, 0.0, 0.0, 0.0], [9.0, 1.0, 0.0, 0.0, 0.0, 0.0]])
    traj = SimpleNamespace(neck_f_peak=f, t=np.tile(np.arange(6) * 1e-3, (2, 1)), f_contact=f + 0.5,
                           mode=np.array([[1, 1, 2, 2, 1, 1], [0, 0, 0, 0, 0, 0]]))
    rows = rerun.trace_rows("v", 794, traj, 0, 1)
    assert [r["cycle"] for r in rows] == [1, 2, 3]
    assert [r["neck_force"] for r in rows] == [0.0, 23.3, 0.0] and rows[1]["f_contact"] == 23.8
    assert [r["mode"] for r in rows] == ["scanning", "recovery", "recovery"] and rows[1]["t"] == 0.002
    assert [r["cycle"] for r in rerun.trace_rows("v", 3, traj, 1, 2)] == [0, 1, 2], "clipped at the start"


def test_one_cycle_contact_drop_outs_are_counted_and_lift_offs_are_not(rerun):
    """A constructed force trace [N]: a one-cycle drop between cycles in contact counts; a lift-off of several
    cycles and the first touch do not."""
    f = np.array([0.0, 12.0, 12.0, 0.0, 12.0, 12.0, 0.0, 0.0, 0.0, 12.0, 3.0, 12.0])
    assert rerun.dropouts(f) == {"contact_cycles": 6, "contact_dropouts": 1}, "3 N is not a drop-out"
