"""Shared fixtures.  Expensive objects are module- or session-scoped so each jitted function compiles once."""

import numpy as np
import pytest

import hicjax


@pytest.fixture(scope="session")
def scene():
    return hicjax.load_scene()


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(0)


def random_arm_states(scene, n, seed=0, spread=0.5):
    """n joint states (q, q̇) within the joint limits, around home."""
    r = np.random.default_rng(seed)
    lo, hi = scene.mj.jnt_range[:7].T
    q = np.clip(np.array(scene.q_home) + r.uniform(-spread, spread, (n, 7)), lo + 0.05, hi - 0.05)
    qd = r.uniform(-1.0, 1.0, (n, 7))
    return q, qd
