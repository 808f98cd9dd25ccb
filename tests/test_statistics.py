"""Paired comparisons and intervals (hicjax.study.statistics) against hand-computed examples (the study's metrics on
constructed records: tests/test_rollout.py)."""

import numpy as np
import pytest

from hicjax.study import statistics

pytestmark = pytest.mark.quick


def test_paired_interval_against_a_hand_computed_example():
    """Differences d = 1, 2, 3, 4: mean 2.5, s = 1.29099, t(0.975, 3) = 3.18245, half-width 2.05426."""
    base = np.array([10.0, 11.0, 9.0, 12.0, np.nan])
    other = base + np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    p = statistics.paired(base, other)
    assert p["n"] == 4, "the pair with a missing value drops out of both sides"
    assert p["mean"] == pytest.approx(2.5)
    assert p["ci95"][0] == pytest.approx(2.5 - 2.05426, abs=1e-4) and p["ci95"][1] == pytest.approx(4.55426, abs=1e-4)
    assert p["d_z"] == pytest.approx(2.5 / 1.290994, rel=1e-5)
    assert p["excludes_zero"] and 0.0 < p["p"] < 0.05
    same = statistics.paired(base, base + 0.0)
    assert same["mean"] == 0.0 and not same["excludes_zero"]
    # unpaired, the same numbers could not tell: the between-scenario spread swamps the shift
    unpaired = statistics.mean_interval(other[:4])["ci95"][0] - statistics.mean_interval(base[:4])["ci95"][1]
    assert unpaired < 0


def test_mean_interval():
    s = statistics.mean_interval([1.0, 2.0, 3.0, np.nan])
    assert s["n"] == 3 and s["mean"] == 2.0
    assert s["ci95"][1] - 2.0 == pytest.approx(4.302653 * 1.0 / np.sqrt(3), rel=1e-5)  # t(0.975, 2) s/√n


def test_paired_events_count_the_discordant_scenarios():
    """McNemar's exact test: 8 scenarios with the event only under the base, 2 only under the other, 5 under
    both; p = P(|X − 5| ≥ 3) for X ~ Bin(10, 1/2) = 2 · 56/1024."""
    base = np.r_[np.ones(8), np.zeros(2), np.ones(5), np.zeros(20)]
    other = np.r_[np.zeros(8), np.ones(2), np.ones(5), np.zeros(20)]
    r = statistics.paired_events(base, other)
    assert (r["only_base"], r["only_other"]) == (8, 2)
    assert r["p"] == pytest.approx(2 * 56 / 1024)
    assert statistics.paired_events(base, base)["p"] == 1.0


def test_holm_adjusts_the_kth_smallest_p_by_the_tests_left():
    """p = 0.01, 0.04, 0.03, 0.005 (m = 4): sorted 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 = 0.04 → 0.06
    (monotone); a NaN stays NaN and does not count in m."""
    adj = statistics.holm([0.01, 0.04, np.nan, 0.03, 0.005])
    assert adj[:2] == pytest.approx([0.03, 0.06]) and np.isnan(adj[2]) and adj[3:] == pytest.approx([0.06, 0.02])
    assert statistics.holm([0.6, 0.9]) == pytest.approx([1.0, 1.0]), "capped at 1"


def test_a_wider_family_widens_the_paired_interval():
    """At alpha/5 the paired interval is t(1 − 0.005, n−1) / t(0.975, n−1) times as wide about the mean."""
    rng = np.random.default_rng(0)
    base = rng.normal(size=40)
    other = base + 0.3 + 0.5 * rng.normal(size=40)
    a, b = statistics.paired(base, other), statistics.paired(base, other, alpha=0.01)
    from scipy import stats as st
    ratio = (b["ci95"][1] - b["ci95"][0]) / (a["ci95"][1] - a["ci95"][0])
    assert ratio == pytest.approx(st.t.ppf(0.995, 39) / st.t.ppf(0.975, 39), rel=1e-9)
