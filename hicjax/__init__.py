"""hicjax: the unified interaction controller of Yan et al. for robotic ultrasound, simulated in MuJoCo MJX."""

from hicjax.core.world import Scene
from hicjax.sim.scene import init_data, load_scene

__all__ = ["Scene", "init_data", "load_scene"]
__version__ = "0.1.0"
