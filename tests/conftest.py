"""Shared fixtures.  Expensive objects are module- or session-scoped so each jitted function compiles once."""

import os
import subprocess
import sys

# XLA's CPU compiles are most of this suite's time (an MJX rollout program takes 40-60 s on two cores).  Its
# legacy emitters compile those programs faster and run them slower, a gain where each program runs briefly:
# measured on the 2-core CPU, the suite 964 s → 672 s (docs/performance.md).  The tests' subprocesses inherit
# it.  Set only where this XLA knows the flag: an unknown flag aborts the process.
FAST_COMPILE = "--xla_cpu_use_fusion_emitters=false"


def _xla_accepts(flag: str) -> bool:
    probe = [sys.executable, "-c", "import jax; jax.devices()"]
    env = {**os.environ, "XLA_FLAGS": f"{os.environ.get('XLA_FLAGS', '')} {flag}", "JAX_PLATFORMS": "cpu"}
    return subprocess.run(probe, env=env, capture_output=True).returncode == 0


if FAST_COMPILE not in os.environ.get("XLA_FLAGS", "") and _xla_accepts(FAST_COMPILE):
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {FAST_COMPILE}".strip()


def child_xla_flags(*flags: str) -> str:
    """XLA_FLAGS for a test's subprocess: ``flags`` and this suite's compile setting."""
    return " ".join(flags + ((FAST_COMPILE,) if FAST_COMPILE in os.environ.get("XLA_FLAGS", "") else ()))


import numpy as np  # noqa: E402  (after XLA_FLAGS: XLA reads them when JAX starts its backend)
import pytest  # noqa: E402

import hicjax  # noqa: E402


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


# Subprocess tests (float64 gradients, forced host devices) start their child when the session's tests are
# collected, so its compiling overlaps the other modules; a module opts in with a ``start_child()`` that
# returns (Popen, stdout file, stderr file).  Such modules run last, so the session waits on a child only
# once every other test is done.  Nothing starts under --collect-only or when the module's tests are
# deselected, and a child still running at the end of the session is killed.
CHILDREN: dict = {}


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: hasattr(item.module, "start_child"))  # stable: the order within each part stays
    if config.option.collectonly:
        return
    for mod in {item.module for item in items}:
        if hasattr(mod, "start_child") and mod.__name__ not in CHILDREN:
            CHILDREN[mod.__name__] = mod.start_child()


def pytest_sessionfinish(session, exitstatus):
    for proc, *_ in CHILDREN.values():
        if proc.poll() is None:
            proc.kill()


def child(module_name: str, start):
    """The (Popen, out, err) of a module's child, started now if collection did not start it."""
    if module_name not in CHILDREN:
        CHILDREN[module_name] = start()
    return CHILDREN[module_name]
