"""Regulate the probe to a pose 5 cm beside home with the hierarchical compliance law; print the error."""

import jax
import jax.numpy as jnp
import numpy as np

import hicjax
from hicjax.core import config
from hicjax.sim import dynamics
from hicjax.sim.scene import mjx
from hicjax.control import controller, robot
from hicjax.cycle import plan

scene = hicjax.load_scene()
home = dynamics.kinematics(scene, jnp.asarray(scene.q_home))
desired = controller.Desired(p=home.p + jnp.array([0.0, 0.05, 0.0]), R=home.R, v=jnp.zeros(6), a=jnp.zeros(6),
                             q1=jnp.asarray(0.0))
params = plan.study_params(config.Config(), scene).controller  # the default gains
tau_max = jnp.asarray(scene.tau_max)


def step(d, _):
    q, qd = d.qpos[:7], d.qvel[:7]
    info = controller.torque(dynamics.decouple(scene, q, qd), qd, q[0], desired, params.K1g, params.K2g, params)
    tau, _ = robot.saturate(info.tau_cmd, tau_max)  # the joints' torque limits
    return mjx.step(scene.mx, d.replace(ctrl=tau)), info.x1_err


_, err = jax.jit(lambda d: jax.lax.scan(step, d, None, length=2000))(hicjax.init_data(scene))
for t in (0, 100, 250, 500, 1000, 1999):
    print(f"t = {t / 1000:5.3f} s   |p - p_d| = {np.linalg.norm(err[t, :3]) * 1e3:7.3f} mm   "
          f"|rot err| = {np.linalg.norm(err[t, 3:]) * 1e3:6.3f} mrad")
