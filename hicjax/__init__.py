"""hicjax: the unified interaction controller of Yan et al. for robotic ultrasound, simulated in MuJoCo MJX."""

from hicjax.scene import Scene, init_data, load_scene

__all__ = ["Scene", "init_data", "load_scene"]
__version__ = "0.1.0"
