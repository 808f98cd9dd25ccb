"""The config's sections: every field with its default, unit, bounds and role, in code.

Every field declares in its metadata what it is for, once:
  traced  a leaf of the rollout's parameter pytree (gains, thresholds, factor shapes, noise levels: sweeps
          vmap them, tuning differentiates the continuous ones); ``plan.study_params`` builds the pytree.
  static  it fixes a shape or a code path of the compiled rollout (the rollout's length, the recording
          stride, the camera's period); the reason is the metadata's value.  ``plan.rollout_spec`` reads them.
  neither the scenario sampling (events, the scan path) or the run (rollouts, seed, strategy).
Loading, overrides and validation: ``config``.
"""

from __future__ import annotations

import dataclasses

FAULT_EPISODES_MAX = 8  # episodes of each windowed fault a rollout holds (sim/faults.py)
CAM_LATE_MAX = 0.5  # [s] the longest extra latency of a camera frame the delay line holds (sim/sensing.py)


def _field(default, *, doc="", positive=False, nonnegative=False, unit_interval=False, choices=None, traced=False,
           static=""):
    """A config field; ``static``: why it fixes the compiled rollout; ``nonnegative``: ≥ 0, its doc ends with 0's meaning."""
    meta = dict(doc=doc, positive=positive, nonnegative=nonnegative, unit_interval=unit_interval, choices=choices,
                traced=traced, static=static)
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


@dataclasses.dataclass
class ControllerCfg:
    K1g: list = _field([1500.0, 1500.0, 1500.0, 100.0, 100.0, 100.0], positive=True, traced=True,
                       doc="maximum main-task stiffness [N/m]x3, [N m/rad]x3")
    K2g: float = _field(50.0, positive=True, traced=True, doc="maximum q1 stiffness [N m/rad]")
    damping: str = _field("paper", choices=("paper", "lambda"),
                          static="it decides whether the law computes the task inertia's square root",
                          doc="paper: d = 2 sqrt(k); lambda: zeta-damping on the task inertia")
    zeta: float = _field(1.0, positive=True, traced=True, doc="damping ratio (damping: lambda)")
    tau_d: bool = _field(True, traced=True, doc="apply the decoupling compensation tau_d")
    cancel_external: bool = _field(False, traced=True, doc="subtract the measured tau_e (printed law)")
    friction_comp: bool = _field(True, traced=True, doc="cancel the joint viscous damping")
    stiffness_filter: float = _field(0.015, nonnegative=True, traced=True,
                                     doc="time constant of the filter from the stiffness schedules to the applied "
                                         "stiffness while it falls [s]; 0: none")
    stiffness_rise: float = _field(0.1, positive=True, traced=True, doc="that filter's time constant while the "
                                                                        "stiffness rises [s]")
    velocity_filter: float = _field(0.01, nonnegative=True, traced=True,
                                    doc="time constant of the low-pass filter of the joint velocity the damping acts "
                                        "on [s]; 0: none")
    limit_margin: float = _field(0.2, positive=True, traced=True, doc="joint-limit zone [rad] of a null-space push-back")
    limit_stiffness: float = _field(100.0, traced=True, doc="the joint-limit spring [N m/rad]; 0: none")
    limit_damping: float = _field(10.0, traced=True, doc="the joint-limit damping at the zone's end [N m s/rad]")
    damping_rate: float = _field(500.0, nonnegative=True, traced=True,
                                 doc="bound on each joint's main-task damping torque's rate [N m/s]; 0: none")
    null_space: str = _field("dynamic", choices=("dynamic", "kinematic"), traced=True,
                             doc="dynamic: the decoupled law; kinematic: the projector I - J1^T J1^T+ with "
                                 "C qd compensation instead of tau_d (ablation)")


@dataclasses.dataclass
class FactorsCfg:
    p: float = _field(6.0, positive=True, traced=True, doc="exponent of b(s)")
    p_scale: list = _field([1.0, 1.0, 1.0, 1.0, 1.0], positive=True, traced=True,
                           doc="per-factor multiples of p, the exponent of b(s) in a_h, a_p, a_f, a_n, a_b")
    r_h: float = _field(0.10, positive=True, traced=True, doc="hand-probe distance scale [m]")
    r_b: float = _field(0.12, positive=True, traced=True, doc="hand-arm distance scale [m]")
    r_p: float = _field(0.09, positive=True, traced=True, doc="neck region radius [m]")
    x_top: float = _field(0.08, traced=True, doc="neck region top, along the neck axis [m]")
    x_bottom: float = _field(-0.08, traced=True, doc="neck region bottom [m]")
    f_0: float = _field(12.0, positive=True, traced=True, doc="contact force threshold [N]")
    tau_0: float = _field(3.0, positive=True, traced=True, doc="null-space torque threshold [N m]")
    f_lead: float = _field(0.04, nonnegative=True, traced=True,
                           doc="force-rate lead of a_f: it reads f_z + f_lead * df_z/dt [s]; 0: f_z alone (the paper)")


@dataclasses.dataclass
class ThresholdsCfg:
    a_ht: float = _field(0.5, unit_interval=True, traced=True)
    a_pt: float = _field(0.5, unit_interval=True, traced=True)
    a_ft: float = _field(0.5, unit_interval=True, traced=True)
    a_nt: float = _field(0.5, unit_interval=True, traced=True)
    a_bt: float = _field(0.5, unit_interval=True, traced=True)
    eps: float = _field(0.02, positive=True, traced=True, doc="position error for the mode test [m]")


@dataclasses.dataclass
class ModesCfg:
    delta: float = _field(0.0008, nonnegative=True, traced=True,
                          doc="avoiding step of x2d [rad/cycle]; 0: no avoiding motion")
    x2d_return: float = _field(0.8, positive=True, traced=True,
                               doc="rate at which the q1 set-point returns to the scan's after avoiding, recovery or "
                                   "guiding [rad/s]")
    T_rec: float = _field(1.5, positive=True, traced=True, doc="recovery min-jerk's (longest) duration [s]")
    recovery_speed: float = _field(0.12, positive=True, traced=True, doc="its peak speed above the neck [m/s]")
    approach_speed: float = _field(0.05, nonnegative=True, traced=True,
                                   doc="peak speed of recovery's descent onto the neck [m/s]; 0: no descent")
    approach_clearance: float = _field(0.005, nonnegative=True, traced=True,
                                       doc="height above the neck where the descent starts [m]; 0: at the surface")
    replan_error: float = _field(0.02, nonnegative=True, traced=True,
                                 doc="recovery restarts from the TCP when this far off its path [m]; 0: never")
    descent_gate: bool = _field(True, traced=True,
                                doc="a recovery begun with the probe off the neck (a_p <= a_pt) rises to its hover "
                                    "point, and its descent waits there until the camera sees the probe over the "
                                    "neck (a_p > a_pt); false: neither")
    handover_time: float = _field(0.1, nonnegative=True, traced=True,
                                  doc="blend of the desired values from the old mode's to the new mode's after a change "
                                      "[s]; 0: switch at once (the paper)")
    stiffness_law: str = _field("default", choices=("default", "paper", "per_mode"), traced=True,
                                doc="default: a_p gates modes only; paper: K1 also scaled by (1-a_p); per_mode: "
                                    "fixed impedances switched with the mode (prior work's baseline, stiffness.mode_stiffness)")
    an_compliance: bool = _field(True, traced=True, doc="K2 drops with a_n (contacting); false: K2 = (1-a_h) K2g")
    condition: str = _field("c_precedence", choices=("c_precedence", "or_grouped"), traced=True,
                            doc="Algorithm 1's task test: c_precedence reads (‖x̃‖<ε && a_p>a_pt || a_f>a_ft) as C does, "
                                "(A∧B)∨C; or_grouped: A∧(B∨C) (docs/design.md §4)")
    switching: str = _field("smooth", choices=("smooth", "hard"), traced=True,
                            doc="smooth factors or steps at the thresholds (baseline)")


# The collision reflex (libfranka's setCollisionBehavior, upper thresholds).  franka_ros's defaults
# (franka_control_node.yaml): joint torques [20, 20, 18, 18, 16, 14, 12] N m, Cartesian forces 20 N.  A scan presses
# the probe up to the patient's 20 N limit (scenario.force_limit) and a doctor guides the probe by hand, both
# intended external forces the robot's estimate includes, so a deployment raises the reflex above them: twice
# franka_ros's values, the reflex a second layer at twice the force limit, still far below ISO/TS 15066's neck
# 150 N (docs/design.md §8: the sources and what the study measured with each).  franka_ros's values stay a named
# variant (sweeps/study.yaml: franka_ros_reflex).
REFLEX_TAU_FRANKA_ROS = [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]  # [N m]
REFLEX_FORCE_FRANKA_ROS = 20.0  # [N]
REFLEX_TAU_DEPLOYED = [2.0 * x for x in REFLEX_TAU_FRANKA_ROS]  # [N m]
REFLEX_FORCE_DEPLOYED = 2.0 * REFLEX_FORCE_FRANKA_ROS  # [N]


@dataclasses.dataclass
class RobotCfg:
    """What the real robot allows (Franka Control Interface documentation, "Robot and interface
    specifications" / "limits for Panda"; libfranka rate_limiting.h; franka_ros franka_control_node.yaml)."""

    rate_limit: bool = _field(True, traced=True, doc="limit the commanded torque's rate per cycle as libfranka's "
                                                    "limitRate does (off: the law's command goes to the motors)")
    tau_rate_max: float = _field(999.999, positive=True, traced=True,
                                 doc="torque-rate limit [N m/s] (libfranka kMaxTorqueRate = 1000 - 1e-3)")
    dq_max: list = _field([2.175] * 4 + [2.61] * 3, positive=True, traced=True, doc="joint velocity limits [rad/s]")
    reflex_tau: list = _field(REFLEX_TAU_DEPLOYED, positive=True, traced=True,
                              doc="collision reflex on the estimated external joint torque [N m] (a stop: "
                                  "stop_reflex); franka_ros's defaults are REFLEX_TAU_FRANKA_ROS")
    reflex_force: float = _field(REFLEX_FORCE_DEPLOYED, positive=True, traced=True,
                                 doc="collision reflex on each base-frame component of the estimated external force "
                                     "[N] (a stop); franka_ros's default is 20")


@dataclasses.dataclass
class TankCfg:
    enabled: bool = _field(True, traced=True)
    T0: float = _field(5.0, positive=True, traced=True, doc="initial energy [J]")
    T_max: float = _field(10.0, positive=True, traced=True, doc="upper bound [J]")
    T_min: float = _field(0.1, positive=True, traced=True, doc="floor [J]")
    sigma: float = _field(0.5, unit_interval=True, traced=True, doc="refill fraction of damping power")
    band: float = _field(1.0, positive=True, traced=True, doc="energy above T_min over which the injections fade out [J]")
    rise: float = _field(0.1, positive=True, traced=True, doc="time a throttled schedule takes to return to full [s]")


@dataclasses.dataclass
class SensingCfg:
    tau_e: str = _field("observer", choices=("observer", "ideal"), static="it selects the external-torque code path",
                        doc="external torque: momentum observer or the simulator's")
    observer_gain: float = _field(100.0, positive=True, traced=True, doc="momentum observer gain [1/s]")
    camera_rate: float = _field(30.0, positive=True, doc="camera rate [Hz]",
                                static="it fixes the camera's sampling period")
    camera_latency: float = _field(0.02, doc="camera latency [s], below one camera period (counted in whole "
                                   "control cycles: rounded to the timestep)",
                                   static="it fixes the camera's delay line")
    camera_noise: float = _field(0.003, traced=True, doc="camera distance noise std [m]")
    ft_noise: float = _field(0.2, traced=True, doc="F/T force noise std [N]")
    ft_torque_noise: float = _field(0.005, traced=True, doc="F/T moment noise std [N m]")
    ft_cutoff: float = _field(30.0, positive=True, traced=True, doc="F/T first-order low-pass cut-off [Hz]")
    f_rate_filter: float = _field(0.01, positive=True, traced=True,
                                  doc="time constant of the filtered derivative of the F/T's f_z (factors.f_lead) [s]")


@dataclasses.dataclass
class FaultsCfg:
    """A real setup's own failures (``sim/faults.py``), every rate 0 by default (off).  Rates are Poisson rates
    of the fault's episodes per minute of a rollout; durations [low, high] uniform ranges [s]."""

    ft_dropout_rate: float = _field(0.0, nonnegative=True, traced=True,
                                    doc="F/T packet dropouts, the reading frozen or zero [1/min]; 0: none")
    ft_dropout_duration: list = _field([0.005, 0.2], positive=True, traced=True, doc="their duration [s]")
    ft_dropout_zero: float = _field(0.5, unit_interval=True, traced=True,
                                    doc="probability that a dropout reads zero instead of the last reading")
    ft_range: float = _field(0.0, nonnegative=True, traced=True,
                             doc="the F/T force range, each axis saturates at ± it [N]; 0: no saturation")
    ft_drift: float = _field(0.0, nonnegative=True, traced=True,
                             doc="F/T force bias drift, in a direction drawn per rollout [N/min]; 0: none")
    ft_spike_rate: float = _field(0.0, nonnegative=True, traced=True,
                                  doc="single-cycle F/T spikes [1/min]; 0: none")
    ft_spike_size: float = _field(5.0, positive=True, traced=True, doc="a spike's force, random direction [N]")
    cmd_miss: float = _field(0.0, unit_interval=True, traced=True,
                             doc="probability that a cycle's torque command is lost (the robot holds the last one)")
    cmd_burst_rate: float = _field(0.0, nonnegative=True, traced=True,
                                   doc="bursts of lost commands [1/min]; 0: none")
    cmd_burst_duration: list = _field([0.002, 0.03], positive=True, traced=True, doc="their duration [s]")
    cam_loss_rate: float = _field(0.0, nonnegative=True, traced=True,
                                  doc="camera outages, no frame delivered [1/min]; 0: none")
    cam_loss_duration: list = _field([0.1, 0.5], positive=True, traced=True, doc="their duration [s]")
    cam_late_rate: float = _field(0.0, nonnegative=True, traced=True,
                                  doc="camera latency spikes, frames sampled in one come late [1/min]; 0: none")
    cam_late_duration: list = _field([0.1, 1.0], positive=True, traced=True, doc="their duration [s]")
    cam_late_extra: float = _field(0.2, nonnegative=True, traced=True,
                                   doc=f"a late frame's extra latency [s], at most {CAM_LATE_MAX:g} s")
    cam_ghost_rate: float = _field(0.0, nonnegative=True, traced=True,
                                   doc="a hand reported near the probe where there is none [1/min]; 0: none")
    cam_ghost_duration: list = _field([0.1, 0.5], positive=True, traced=True, doc="their duration [s]")
    cam_ghost_distance: float = _field(0.05, positive=True, traced=True, doc="the ghost hand's distance to the TCP [m]")
    tau_noise: float = _field(0.0, nonnegative=True, traced=True,
                              doc="noise std of the joint torques the observer reads [N m]; 0: none")
    tau_bias: float = _field(0.0, nonnegative=True, traced=True,
                             doc="std of their per-joint bias, drawn per rollout [N m]; 0: none")


NECK_POPULATIONS = ("mixed", "healthy", "stiff_neck")  # scenario.neck_population


@dataclasses.dataclass
class EventCfg:
    """One interaction type: it occurs with probability ``prob``; onset, duration and magnitude are drawn
    uniformly from their [low, high] ranges."""

    prob: float = _field(0.0, unit_interval=True)
    onset: list = _field([2.0, 4.0], doc="[s]")
    duration: list = _field([0.5, 1.0], doc="[s]")
    magnitude: list = _field([0.0, 0.0], doc="unit depends on the event (see scenario.py)")


def _event(prob, onset, duration, magnitude):
    return dataclasses.field(default_factory=lambda: EventCfg(prob, list(onset), list(duration), list(magnitude)))


@dataclasses.dataclass
class ScenarioCfg:
    duration: float = _field(12.0, positive=True, doc="rollout length [s] (the scan's 8 s, start-up, interruptions)",
                             static="it fixes the number of control cycles")
    known_at: list = _field([0.2, 0.5], doc="time the scan path becomes known [s], range")
    scan_T: float = _field(8.0, positive=True, doc="task time T of the scan path [s]")
    scan_length: float = _field(0.06, positive=True, doc="length of the scan path along the neck [m] (7.5 mm/s)")
    target_force: float = _field(10.0, positive=True, doc="pre-load force the path is designed for [N]")
    solver_iterations: int = _field(1, positive=True, static="it changes the simulated model",
                                    doc="MuJoCo's constraint-solver iterations (1: reverse-mode gradients work; "
                                        "more: a converged solve of the joint limits for forward runs)")
    force_limit: float = _field(20.0, positive=True, doc="safety limit of the contact force [N]",
                                static="it is compiled into the over-limit counter")
    path_depth: float = _field(0.0, nonnegative=True, doc="depth of the scan path below the neck surface [m]; 0: "
                                                          "designed from the gains, to settle at target_force")
    push: EventCfg = _event(0.3, [1.5, 4.0], [0.3, 0.8], [5.0, 15.0])  # patient pushes the probe [N]
    sway: EventCfg = _event(0.3, [1.0, 3.0], [1.0, 3.0], [0.003, 0.01])  # sway amplitude [m]
    lean: EventCfg = _event(0.3, [1.5, 4.0], [0.8, 1.5], [0.01, 0.02])  # lean into the probe [m]
    turn: EventCfg = _event(0.2, [1.5, 4.0], [0.6, 1.2], [0.08, 0.12])  # head turned away [m]
    sneeze: EventCfg = _event(0.2, [1.5, 4.5], [0.15, 0.3], [0.01, 0.02])  # fast bump [m]
    grasp: EventCfg = _event(0.25, [1.5, 3.5], [1.0, 2.0], [0.03, 0.08])  # doctor leads the probe [m]
    approach: EventCfg = _event(0.3, [1.0, 4.0], [0.8, 1.5], [0.02, 0.05])  # hand-link gap [m]
    contact: EventCfg = _event(0.3, [1.0, 4.5], [0.5, 1.0], [10.0, 40.0])  # the doctor's push on the elbow [N]
    randomize_model: bool = _field(True, doc="neck stiffness, probe mass, joint damping")
    neck_population: str = _field("mixed", choices=NECK_POPULATIONS,
                                  doc="whose necks the tissue's stiffness is drawn from (randomize_model): 'healthy', "
                                      "'stiff_neck' (fibrotic, after radiotherapy) or 'mixed' (healthy, and fibrotic "
                                      "in neck_fibrotic_fraction of rollouts); sim/scenario.py gives the sources")
    neck_healthy_sd: float = _field(0.305, positive=True, doc="healthy necks: the standard deviation × nominal of the "
                                                              "normal about the nominal 1, before its truncation")
    neck_healthy_range: list = _field([0.4, 1.6], positive=True, doc="healthy necks: that normal's truncation × nominal")
    neck_fibrotic_range: list = _field([3.6, 8.4], positive=True, doc="fibrotic necks: uniform × nominal")
    neck_fibrotic_fraction: float = _field(0.1, unit_interval=True, doc="mixed: the share of fibrotic necks")
    neck_damping: float = _field(10.0, positive=True, doc="the nominal neck tissue's damping along the contact's "
                                                          "normal [N s/m] (sim/tissue.py), × √ of the rollout's "
                                                          "stiffness scale")


@dataclasses.dataclass
class RunCfg:
    rollouts: int = _field(8, positive=True, doc="number of randomized rollouts")
    seed: int = _field(0, doc="random seed")
    stride: int = _field(10, positive=True, doc="record every stride-th control cycle",
                         static="it fixes the Trajectory's length")
    strategy: str = _field("auto", choices=("auto", "vmap", "loop"),
                           doc="batch execution: vmap (GPU), a loop of jitted rollouts (CPU), auto by backend")
    physics: str = _field("jax", choices=("jax", "warp"), static="it selects the simulator's implementation",
                          doc="MJX's implementation of the physics: jax (differentiable) or warp (MuJoCo Warp, "
                              "forward only; needs warp-lang: pip install 'hicjax[warp]')")
    warp_graph: str = _field("auto", choices=("auto", "none", "warp", "warp_staged", "warp_staged_ex"),
                             static="it selects MuJoCo Warp's CUDA-graph mode",
                             doc="physics: warp only — how its kernels are captured as CUDA graphs (MJX's GraphMode; "
                                 "auto: MJX's choice for the device)")


@dataclasses.dataclass
class Config:
    controller: ControllerCfg = dataclasses.field(default_factory=ControllerCfg)
    factors: FactorsCfg = dataclasses.field(default_factory=FactorsCfg)
    thresholds: ThresholdsCfg = dataclasses.field(default_factory=ThresholdsCfg)
    modes: ModesCfg = dataclasses.field(default_factory=ModesCfg)
    tank: TankCfg = dataclasses.field(default_factory=TankCfg)
    robot: RobotCfg = dataclasses.field(default_factory=RobotCfg)
    sensing: SensingCfg = dataclasses.field(default_factory=SensingCfg)
    faults: FaultsCfg = dataclasses.field(default_factory=FaultsCfg)
    scenario: ScenarioCfg = dataclasses.field(default_factory=ScenarioCfg)
    run: RunCfg = dataclasses.field(default_factory=RunCfg)


EVENTS = tuple(f.name for f in dataclasses.fields(ScenarioCfg) if isinstance(getattr(ScenarioCfg(), f.name), EventCfg))
