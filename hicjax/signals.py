"""What the stages of one control cycle share: the static ``Context`` of a rollout and the ``Signals`` record.

Every stage of the cycle (``rollout.cycle``) has one signature,

    state, sig = stage.step(ctx, state, sp, sig)

with ``ctx`` the rollout's static context (the controller's scene model, the geometry, the RolloutSpec and the
constants taken from them), ``state`` the stage's own state (``None`` for a stateless stage), ``sp`` the
rollout's StudyParams (each stage reads its own part) and ``sig`` the Signals record: what the stages have
computed so far in this cycle, each field written by one stage and read by the later ones.  A stage's ``init``
has the same shape without a state, ``state, sig = stage.init(ctx, sp, sig)``.  The cycle's record
(``rollout.Trajectory``) is made from the new states and the signals.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, NamedTuple

import jax
import jax.numpy as jnp

if TYPE_CHECKING:
    from hicjax.controller import Desired, TorqueInfo
    from hicjax.dynamics import Decoupled
    from hicjax.factors import Factors
    from hicjax.humans import Humans
    from hicjax.robot import Sent
    from hicjax.rollout import RolloutSpec
    from hicjax.scenario import Geometry, Scenario
    from hicjax.scene import Scene
    from hicjax.sensing import Sensed
    from hicjax.tank import Books


@dataclasses.dataclass(frozen=True)
class Context:
    """The static part of a rollout the stages read: the controller's (nominal) scene, the geometry, the spec,
    and q_lo, q_hi (7,) the joint range [rad], tau_max (7,) the torque limits [N m], patient_R (3, 3) the
    patient frame's orientation."""

    scene: Scene
    geo: Geometry
    rs: RolloutSpec
    q_lo: jax.Array
    q_hi: jax.Array
    tau_max: jax.Array
    patient_R: jax.Array

    @property
    def dt(self) -> float:
        """[s] the control period."""
        return self.rs.dt

    @classmethod
    def make(cls, scene: Scene, geo: Geometry, rs: RolloutSpec) -> Context:
        q_lo, q_hi = (jnp.asarray(x) for x in scene.mj.jnt_range[:7].T)
        return cls(scene=scene, geo=geo, rs=rs, q_lo=q_lo, q_hi=q_hi, tau_max=jnp.asarray(scene.tau_max),
                   patient_R=jnp.asarray(geo.patient_R, float))


class Signals(NamedTuple):
    """One cycle's signals, in the order the stages write them (``None`` until written).

    Attributes:
      k: () int32 the cycle.  t: () [s] its time.  key: the rollout's sensor-noise key.
      sc: the rollout's scenario (the scan path at its depth).  model: the simulated mjx.Model.
      d: the simulator's data at the cycle's start (``physics.read``).  q, qd: (7,) the arm's joint state
        [rad, rad/s].  dec: the decoupled dynamics at (q, q̇).
      hum: the humans (``humans``).  y: the measurements (``sensing``).  fa: the five factors (``factors``).
      mode: () int32 the mode of Algorithm 1, des: the desired values as the modes ask for them, mode_changed:
        () bool, the mode changed in this cycle (``modes``); des then as the tank applies them (``tank.apply``).
      K1_target: (6,), K2_target: () the stiffness schedules' targets (``stiffness``).
      K1: (6,), K2: () the stiffness applied, x1_err: (6,) x̃1 to the applied set-point (``tank.apply``).
      info: the law's terms (``controller``).
      tau_raw: (7,) the law's command after the tank's injection gate (``tank.inject``).
      sent: what the robot interface sends (``robot``).  d_next: the simulator's data after the step,
        mocap_pos: (nmocap, 3) the mocap positions applied (``physics.step``).
      books: the energy books of the cycle (``tank.settle``).
    """

    k: jax.Array
    t: jax.Array
    key: jax.Array
    sc: Scenario
    model: Any
    d: Any = None
    q: jax.Array | None = None
    qd: jax.Array | None = None
    dec: Decoupled | None = None
    hum: Humans | None = None
    y: Sensed | None = None
    fa: Factors | None = None
    mode: jax.Array | None = None
    des: Desired | None = None
    mode_changed: jax.Array | None = None
    K1_target: jax.Array | None = None
    K2_target: jax.Array | None = None
    K1: jax.Array | None = None
    K2: jax.Array | None = None
    x1_err: jax.Array | None = None
    info: TorqueInfo | None = None
    tau_raw: jax.Array | None = None
    sent: Sent | None = None
    d_next: Any = None
    mocap_pos: jax.Array | None = None
    books: Books | None = None
