"""One place turns a Config into everything a run needs: ``make_plan(cfg)`` → the static ``RolloutSpec``,
the traced ``StudyParams``, the scene's geometry, the rollout function (made once per scene and spec, so its
compiled forms are shared) and, through ``Plan.batch``, the batch inputs.

What is static and what is traced is read from the config fields' metadata (``config``); the timestep,
the torque limits and the joint limits come from the scene model.  A continuous traced config field
``section.name`` is the leaf at the same path of the StudyParams pytree, which is how tuning replaces it
(``with_values``).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax.numpy as jnp

from hicjax.core import config as config_mod
from hicjax.core.config import Config, ConfigError
from hicjax.core.world import Geometry, RolloutSpec, Scene
from hicjax.sim.scenario import Batch, geometry, sample_batch
from hicjax.sim.scene import is_warp, load_scene
from hicjax.sim.faults import FaultParams
from hicjax.sim.sensing import SensingParams
from hicjax.control.controller import ControllerParams
from hicjax.control.factors import FactorParams, Thresholds
from hicjax.control.modes import ModeParams
from hicjax.control.robot import RobotParams
from hicjax.control.stiffness import PerMode, mode_table
from hicjax.control.tank import TankParams
from hicjax.cycle.rollout import StudyParams, make_rollout

AVOID_MARGIN = 0.1  # [rad] avoiding keeps q1 this far inside its limits
MAX_WINDOWS = 10**7  # records per rollout (~500 bytes each): beyond, one rollout's record outgrows a host's memory


def as_float(x):
    """A traced leaf in JAX's default float width (float32, or float64 under jax_enable_x64)."""
    return jnp.asarray(x, dtype=float)


def study_params(cfg: Config, scene: Scene) -> StudyParams:
    """The traced part of ``cfg``; the avoiding limits come from joint 1's range in the scene."""
    f = as_float
    c, fa, th, mo, ta, se = cfg.controller, cfg.factors, cfg.thresholds, cfg.modes, cfg.tank, cfg.sensing
    q1_lo, q1_hi = (float(x) for x in scene.mj.jnt_range[0])
    return StudyParams(
        controller=ControllerParams(K1g=f(c.K1g), K2g=f(c.K2g), zeta=f(c.zeta),
                                    lambda_damping=f(c.damping == "lambda"), use_tau_d=f(c.tau_d),
                                    cancel_external=f(c.cancel_external), friction_comp=f(c.friction_comp),
                                    kinematic_null=f(c.null_space == "kinematic"),
                                    stiffness_filter=f(c.stiffness_filter),
                                    stiffness_rise=f(c.stiffness_rise), velocity_filter=f(c.velocity_filter),
                                    limit_margin=f(c.limit_margin), limit_stiffness=f(c.limit_stiffness),
                                    limit_damping=f(c.limit_damping), damping_rate=f(c.damping_rate)),
        factors=FactorParams(**{k: f(getattr(fa, k)) for k in FactorParams._fields}),
        thresholds=Thresholds(**{k: f(getattr(th, k)) for k in Thresholds._fields}),
        modes=ModeParams(delta=f(mo.delta), T_rec=f(mo.T_rec), q1_min=f(q1_lo + AVOID_MARGIN),
                         q1_max=f(q1_hi - AVOID_MARGIN), handover_time=f(mo.handover_time),
                         or_grouped=f(mo.condition == "or_grouped"), x2d_return=f(mo.x2d_return),
                         approach_speed=f(mo.approach_speed), approach_clearance=f(mo.approach_clearance),
                         recovery_speed=f(mo.recovery_speed),
                         replan_error=f(mo.replan_error), descent_gate=f(mo.descent_gate)),
        tank=TankParams(**{k: f(getattr(ta, k)) for k in TankParams._fields}),
        sensing=SensingParams(**{k: f(getattr(se, k)) for k in SensingParams._fields}),
        faults=FaultParams(**{k: f(getattr(cfg.faults, k)) for k in FaultParams._fields}),
        robot=RobotParams(**{k: f(getattr(cfg.robot, k)) for k in RobotParams._fields}),
        paper_law=f(mo.stiffness_law == "paper"), hard_switch=f(mo.switching == "hard"),
        an_compliance=f(mo.an_compliance),
        design_force=f(cfg.scenario.target_force if cfg.scenario.path_depth == 0 else 0.0),
        per_mode=PerMode(f(mo.stiffness_law == "per_mode"), *(f(x) for x in mode_table()),
                         f_scan=f(cfg.scenario.target_force)),
    )


def rollout_spec(cfg: Config, scene: Scene) -> RolloutSpec:
    """The static part of ``cfg`` (its fields with ``static`` metadata) at the scene's timestep."""
    dt = float(scene.mj.opt.timestep)
    steps = int(round(cfg.scenario.duration / dt))
    stride = cfg.run.stride
    steps -= steps % stride
    if steps == 0:
        raise ConfigError(f"scenario.duration {cfg.scenario.duration} s is shorter than one stride "
                          f"({stride} cycles of {dt} s)")
    if steps // stride > MAX_WINDOWS:
        raise ConfigError(f"scenario.duration {cfg.scenario.duration} s at run.stride {stride} records "
                          f"{steps // stride:.3g} windows per rollout (about {steps // stride * 500 / 1e9:.3g} GB); at "
                          f"most {MAX_WINDOWS:.0e}: shorten the duration or raise run.stride")
    period = max(1, int(round(1.0 / (cfg.sensing.camera_rate * dt))))
    latency = int(round(cfg.sensing.camera_latency / dt))
    if latency >= period:
        raise ConfigError(f"sensing.camera_latency {cfg.sensing.camera_latency} s is {latency} control cycles, not "
                          f"below the camera's period of {period} cycles: lower it or the camera rate")
    return RolloutSpec(steps=steps, stride=stride, dt=dt, camera_period=period,
                       camera_latency=latency, ideal_tau_e=cfg.sensing.tau_e == "ideal",
                       force_limit=cfg.scenario.force_limit, inertia_damping=cfg.controller.damping == "lambda")


def param_path(key: str) -> tuple[str, str]:
    """The StudyParams path of a continuous traced config key; a ConfigError for any other key."""
    flat = config_mod.fields(Config())
    if key not in flat:
        raise ConfigError(f"unknown config key {key!r}")
    value, f = flat[key]
    if not f.metadata.get("traced") or isinstance(value, (bool, str)):
        raise ConfigError(f"{key} is not a continuous traced parameter "
                          f"({'a choice' if isinstance(value, (bool, str)) else 'static or a scenario setting'})")
    section, name = key.split(".")
    return section, name


def with_values(sp: StudyParams, values: dict) -> StudyParams:
    """``sp`` with the leaves of continuous traced config keys replaced: {key: value} (arrays or tracers)."""
    for key, v in values.items():
        section, name = param_path(key)
        sp = sp._replace(**{section: getattr(sp, section)._replace(**{name: v})})
    return sp


_ROLLOUTS: dict = {}  # (id(scene), spec) -> (scene, geometry, rollout): one rollout function per scene and spec


@dataclasses.dataclass(frozen=True)
class Plan:
    """Everything a run of one config needs (see the module docstring)."""

    cfg: Config
    scene: Scene
    spec: RolloutSpec
    params: StudyParams
    geometry: Geometry
    rollout: Callable  # (params, scenario, variation, key) -> (Carry, Trajectory)

    def batch(self, n: int | None = None, seed: int | None = None, first: int = 0) -> Batch:
        """Rollouts first..first+n−1 of ``seed`` (defaults: the config's run.rollouts and run.seed)."""
        return sample_batch(self.cfg, self.geometry, self.cfg.run.rollouts if n is None else n,
                            self.cfg.run.seed if seed is None else seed, first)


def make_plan(cfg: Config, scene: Scene | None = None, **spec_changes) -> Plan:
    """The plan of ``cfg`` on ``scene`` (the packaged one by default); ``spec_changes`` replace RolloutSpec
    fields the config does not set (``remat``, ``grad_window`` for reverse-mode gradients)."""
    iterations = cfg.scenario.solver_iterations
    if scene is None:
        try:
            scene = load_scene(solver_iterations=None if iterations == 1 else iterations, physics=cfg.run.physics,
                               warp_graph=cfg.run.warp_graph)
        except ValueError as e:
            raise ConfigError(str(e)) from None
    if int(scene.mj.opt.iterations) != iterations:
        raise ConfigError(f"scenario.solver_iterations is {iterations} but the scene given solves with "
                          f"{int(scene.mj.opt.iterations)}: load it with load_scene(solver_iterations={iterations})")
    if is_warp(scene) != (cfg.run.physics == "warp"):
        raise ConfigError(f"run.physics is {cfg.run.physics} but the scene given simulates with "
                          f"{'warp' if is_warp(scene) else 'jax'}: load it with "
                          f"load_scene(physics={cfg.run.physics!r})")
    rs = dataclasses.replace(rollout_spec(cfg, scene), **spec_changes)
    key = (id(scene), rs)
    if key not in _ROLLOUTS:
        geo = geometry(scene)
        _ROLLOUTS[key] = (scene, geo, make_rollout(scene, geo, rs))
    _, geo, ro = _ROLLOUTS[key]
    return Plan(cfg=cfg, scene=scene, spec=rs, params=study_params(cfg, scene), geometry=geo, rollout=ro)
