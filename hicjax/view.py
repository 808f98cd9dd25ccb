"""``hicjax view RUN_DIR --rollout I``: replay a recorded rollout in MuJoCo's interactive viewer, with the time,
the mode and ᴱf_z written in the viewer's corner.

The replay steps through the recorded windows (``qpos`` and ``mocap_pos`` of ``trajectories.npz``) at the
recording's own pace (``speed`` × real time) and loops until the window is closed; nothing is simulated
again.  The viewer needs a display (an X server or Wayland); without one, ``hicjax render`` writes a GIF.
"""

from __future__ import annotations

import os
import time
from typing import Callable

import numpy as np

from hicjax.replay import caption, load_rollout


class NoDisplayError(RuntimeError):
    """No window can be opened here."""


def replay(rec: dict, show: Callable[[np.ndarray, np.ndarray, str], bool], *, speed: float = 1.0,
           sleep: Callable[[float], None] = time.sleep, clock: Callable[[], float] = time.perf_counter,
           loops: int | None = None) -> int:
    """Shows every recorded window in turn: ``show(qpos, mocap_pos, caption) -> keep going``, paced so that
    one second of simulated time takes 1/``speed`` s; ``loops`` passes over the recording (None: until ``show``
    returns False).  Returns the number of frames shown."""
    t = np.asarray(rec["t"], float)
    faults = rec.get("fault_cycles")  # (T, len(FAULT_FLAGS)) where the run recorded faults
    shown, passes = 0, 0
    while loops is None or passes < loops:
        start = clock()
        for i in range(len(t)):
            wait = (t[i] - t[0]) / speed - (clock() - start)
            if wait > 0:
                sleep(wait)
            text = caption(rec["t"][i], rec["mode"][i], rec["f_z"][i], faults[i] if faults is not None else ())
            if not show(rec["qpos"][i], rec["mocap_pos"][i], text):
                return shown
            shown += 1
        passes += 1
    return shown


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(run_dir: str, rollout: int = 0, *, speed: float = 1.0) -> int:
    """Opens the viewer on rollout ``rollout`` of ``run_dir`` and replays it until the window is closed."""
    rec = load_rollout(run_dir, rollout)
    if not _has_display():
        raise NoDisplayError("no display to open MuJoCo's viewer on (DISPLAY and WAYLAND_DISPLAY are unset); "
                             f"`hicjax render {run_dir} --rollout {rollout}` writes the rollout as a GIF instead")
    import mujoco
    import mujoco.viewer

    from hicjax.sim.scene import scene_for_qpos

    m = scene_for_qpos(rec["qpos"].shape[-1]).mj
    d = mujoco.MjData(m)
    try:
        handle = mujoco.viewer.launch_passive(m, d)
    except Exception as e:  # noqa: BLE001 — GLFW's own errors do not say what to do
        raise NoDisplayError(f"MuJoCo's viewer could not open a window ({e}); `hicjax render {run_dir} "
                             f"--rollout {rollout}` writes the rollout as a GIF instead") from None

    def show(qpos, mocap_pos, text) -> bool:
        if not handle.is_running():
            return False
        with handle.lock():
            d.qpos[:], d.mocap_pos[:] = qpos, mocap_pos
            mujoco.mj_forward(m, d)
            handle.set_texts((None, None, text, None))
        handle.sync()
        return True

    try:
        return replay(rec, show, speed=speed)
    finally:
        handle.close()
