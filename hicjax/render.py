"""``hicjax render RUN_DIR --rollout I``: a GIF of one rollout of a run directory, from MuJoCo's offscreen
renderer, with the time, the current mode and ᴱf_z written on every frame.

The frames replay the recorded Trajectory (``qpos`` and ``mocap_pos`` of every recording window, saved in
``trajectories.npz``); nothing is simulated again.  Rendering needs an OpenGL backend without a display:
EGL on a GPU machine, OSMesa on a CPU (Debian: ``libosmesa6``); ``MUJOCO_GL`` picks it and must be set
before mujoco is imported, which ``hicjax render`` does (egl when an NVIDIA device is present, else osmesa).
"""

from __future__ import annotations

import os

import numpy as np

from hicjax.replay import caption, load_rollout


def default_backend() -> str:
    return "egl" if os.path.exists("/dev/nvidia0") else "osmesa"


def frame_rows(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the recorded rows nearest to frame times 0, 1/fps, 2/fps, … within the recording."""
    times = np.arange(t[0], t[-1] + 1e-9, 1.0 / fps)
    return np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))


def overlay(image: np.ndarray, text: str):
    """A PIL image of ``image`` (H, W, 3) uint8 with ``text`` on a dark band at the top."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(image)
    draw = ImageDraw.Draw(im)
    draw.rectangle([0, 0, im.width, 14], fill=(0, 0, 0))
    draw.text((4, 2), text, fill=(255, 255, 255))
    return im


def write_gif(images: list, path: str, fps: float) -> None:
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0)


class SceneRenderer:
    """MuJoCo's offscreen renderer of the packaged scene whose positions are ``nq`` wide (``scene_for_qpos``),
    looking from the side at the point halfway between the arm's base and the patient's neck (its position in
    ``mocap_pos`` (nmocap, 3))."""

    def __init__(self, width: int, height: int, mocap_pos: np.ndarray, nq: int):
        import mujoco

        from hicjax.sim.scene import scene_for_qpos

        self.mujoco = mujoco
        scene = scene_for_qpos(nq)
        self.m = scene.mj
        self.d = mujoco.MjData(self.m)
        try:
            self.r = mujoco.Renderer(self.m, height, width)
        except Exception as e:  # noqa: BLE001 — the GL backend's own errors are cryptic; say what to install
            raise RuntimeError(f"offscreen rendering failed with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} ({e}); "
                               "it needs EGL (an NVIDIA driver) or OSMesa (Debian: apt install libosmesa6)") from None
        self.cam = mujoco.MjvCamera()
        self.cam.distance, self.cam.azimuth, self.cam.elevation = 1.6, 150.0, -25.0
        self.cam.lookat[:] = 0.5 * np.asarray(mocap_pos[scene.ids.patient_mocap]) + np.array([0.0, 0.0, 0.2])

    def __call__(self, qpos: np.ndarray, mocap_pos: np.ndarray) -> np.ndarray:
        self.d.qpos[:] = qpos
        self.d.mocap_pos[:] = mocap_pos
        self.mujoco.mj_forward(self.m, self.d)
        self.r.update_scene(self.d, camera=self.cam)
        return self.r.render()

    def close(self) -> None:
        self.r.close()


def render(run_dir: str, rollout: int, out: str, *, fps: float = 20.0, width: int = 320, height: int = 240,
           renderer=None, progress=None) -> int:
    """Writes the GIF ``out``; returns the number of frames.  ``renderer(qpos, mocap_pos) -> (H, W, 3)``
    defaults to a SceneRenderer."""
    rec = load_rollout(run_dir, rollout)
    rows = frame_rows(rec["t"], fps)
    own = renderer is None
    renderer = SceneRenderer(width, height, rec["mocap_pos"][0], rec["qpos"].shape[-1]) if own else renderer
    try:
        images = []
        for j, i in enumerate(rows):
            images.append(overlay(renderer(rec["qpos"][i], rec["mocap_pos"][i]),
                                  caption(rec["t"][i], rec["mode"][i], rec["f_z"][i], rec["fault_cycles"][i])))
            if progress:
                progress(j + 1, len(rows))
    finally:
        if own:
            renderer.close()
    write_gif(images, out, fps)
    return len(rows)
