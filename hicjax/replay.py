"""A recorded rollout read back from a run directory (``trajectories.npz``), for ``hicjax render`` and
``hicjax view``: nothing is simulated again."""

from __future__ import annotations

import os

import numpy as np

from hicjax.control import modes
from hicjax.cycle.rollout import FAULT_FLAGS


def load_rollout(run_dir: str, rollout: int) -> dict:
    """The recorded fields of rollout ``rollout`` of a run directory: t, mode, f_z, qpos, mocap_pos, and
    fault_cycles (T, len(FAULT_FLAGS)) where the run recorded faults (zeros otherwise)."""
    path = os.path.join(run_dir, "trajectories.npz")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path!r} does not exist: give a run directory written by `hicjax run`")
    z = np.load(path)
    missing = [k for k in ("t", "mode", "f_z", "qpos", "mocap_pos") if k not in z]
    if missing:
        raise ValueError(f"{path!r} has no {missing}: it was written by an older hicjax; rerun `hicjax run`")
    n = z["t"].shape[0]
    if not 0 <= rollout < n:
        raise ValueError(f"--rollout {rollout}: the run has rollouts 0..{n - 1}")
    rec = {k: z[k][rollout] for k in ("t", "mode", "f_z", "qpos", "mocap_pos")}
    rec["fault_cycles"] = (z["fault_cycles"][rollout] if "fault_cycles" in z
                           else np.zeros((len(rec["t"]), len(FAULT_FLAGS)), np.int32))
    return rec


def caption(t: float, mode: int, f_z: float, faults=()) -> str:
    """The frame's text: time, mode, ᴱf_z and the faults on in its window (``faults``: its fault_cycles row)."""
    on = [n.replace("_", " ") for n, c in zip(FAULT_FLAGS, faults) if c > 0]
    return (f"t = {t:5.2f} s   {modes.MODE_NAMES[int(mode)]:<10s}   Ef_z = {f_z:5.1f} N"
            + (f"   FAULT: {', '.join(on)}" if on else ""))
