"""The closed loop: one control cycle (sense → factors → modes → tank → controller → mjx.step) and a
``lax.scan`` rollout returning (final carry, Trajectory), decimated by a stride.

Timing of one cycle k (t = k dt, dt = 1 ms): the arm state (q, q̇) is read from the simulator; the F/T
reading and the simulator's constraint forces are those of the step just taken (1 ms old, as on a real
1 kHz loop); the torque computed now is applied during the next step.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hicjax import controller as ctl
from hicjax import dynamics, factors, modes, scenario, sensing, tank
from hicjax.config import Config, StudyParams
from hicjax.scene import Scene, init_data, mjx

DT = 1e-3  # [s], the scene's timestep (checked in make_rollout)
TAU_RATE_LIMIT = 1000.0  # [N m/s], Franka's torque rate limit


class Carry(NamedTuple):
    d: mjx.Data
    mode: modes.ModeState
    tank: tank.TankState
    obs: sensing.ObserverState
    cam: sensing.CameraState
    doc: scenario.DoctorState
    tau_prev: jax.Array  # (7,) last applied torque [N m]
    p_diss: jax.Array  # () damping power of the last cycle [W]
    E_port: jax.Array  # () ∫ q̇ᵀ τ_e dt so far [J]
    ft: jax.Array  # (6,) filtered F/T: f_E (3,) [N] in {E}, then the TCP torque of F_1e (3,) [N m]
    k: jax.Array  # () int32 cycle


class Trajectory(NamedTuple):
    """One record per ``stride`` cycles: instantaneous values at the window's last cycle, and over the
    window: maxima (``*_peak``), counts (``*_cycles``, ``transitions``).  Shapes (T,) or (T, n)."""

    t: jax.Array  # [s]
    mode: jax.Array  # int32
    a: jax.Array  # (T, 5) a_h, a_p, a_f, a_n, a_b
    K1: jax.Array  # (T, 6) applied main-task stiffness
    K2: jax.Array  # (T,)
    x1_err: jax.Array  # (T, 6)
    x2_err: jax.Array  # (T,)
    p: jax.Array  # (T, 3) TCP position
    p_d: jax.Array  # (T, 3) desired TCP position
    f_z: jax.Array  # (T,) ᴱf_z as measured [N]
    f_contact: jax.Array  # (T,) true probe–neck normal force proxy: ᴱf_z without noise [N]
    t_p: jax.Array  # (T,) task progress [s]
    tank: jax.Array  # (T,) tank energy [J]
    H: jax.Array  # (T,) storage [J]
    E_port: jax.Array  # (T,) energy supplied through the ports [J]
    tau: jax.Array  # (T, 7)
    q1: jax.Array  # (T,)
    f_z_peak: jax.Array  # (T,) max ᴱf_z (true) in the window
    tau_rate_peak: jax.Array  # (T,) max |τ̇| [N m/s]
    tau_jump_peak: jax.Array  # (T,) max |τ_k − τ_k−1| over the cycles with a mode change [N m]
    link_force_peak: jax.Array  # (T,) max doctor–link force [N]
    grasp_force: jax.Array  # (T,) mean hand–probe coupling force [N]
    over_limit_cycles: jax.Array  # (T,) cycles with f_contact above the force limit
    sat_cycles: jax.Array  # (T,) cycles with a saturated joint torque
    transitions: jax.Array  # (T,) mode changes in the window
    nonfinite: jax.Array  # (T,) bool: NaN/inf in the state
    limit: jax.Array  # (T,) bool: a joint beyond its range by > 0.01 rad
    qpos: jax.Array  # (T, nq) simulator positions (arm, neck tissue) before the window's last step
    mocap_pos: jax.Array  # (T, nmocap, 3) patient base and the two hands, as applied (for hicjax render)


@dataclasses.dataclass(frozen=True)
class RolloutSpec:
    """The static part of a rollout (fixes shapes and code paths)."""

    steps: int
    stride: int
    camera_period: int  # cycles
    camera_latency: float  # [s]
    ideal_tau_e: bool
    force_limit: float  # [N]
    inertia_damping: bool = False  # controller.damping is "lambda": the law computes Λ1^½
    remat: bool = False  # jax.checkpoint each cycle (reverse-mode gradients: memory of one carry per cycle)
    grad_window: int = 0  # > 0: truncated backpropagation, the carry's gradient is cut every this many cycles


def spec(cfg: Config) -> RolloutSpec:
    steps = int(round(cfg.scenario.duration / DT))
    stride = cfg.run.stride
    steps -= steps % stride
    if steps == 0:
        raise ValueError(f"scenario.duration {cfg.scenario.duration} s is shorter than one stride "
                         f"({stride} cycles)")
    return RolloutSpec(steps=steps, stride=stride, camera_period=max(1, int(round(1.0 / (cfg.sensing.camera_rate * DT)))),
                       camera_latency=cfg.sensing.camera_latency, ideal_tau_e=cfg.sensing.tau_e == "ideal",
                       force_limit=cfg.scenario.force_limit, inertia_damping=cfg.controller.damping == "lambda")


def _camera_truth(kin, hands_pos, hand_links, neck_p, neck_R):
    d_h = jnp.min(jnp.stack([jnp.linalg.norm(h - kin.p) for h in hands_pos]))
    d_b = jnp.min(jnp.stack([hl[0] for hl in hand_links]))
    d_p = neck_R.T @ (kin.p - neck_p)
    return jnp.concatenate([jnp.stack([d_h, d_b]), d_p])


def _avoid_side(geo, kin, hands_pos):
    """Sign of Δ that turns joint 1 away from the nearer hand: away from the side of the arm's vertical
    plane the hand is on (a hand on the arm's right, −lateral, gives Δ > 0 as in the paper)."""
    elbow = kin.frames_p[scenario.ELBOW]
    u = elbow[:2] / jnp.linalg.norm(elbow[:2])
    lateral = jnp.array([-u[1], u[0], 0.0])
    d = jnp.stack([jnp.linalg.norm(h - elbow) for h in hands_pos])
    h = jnp.where(d[0] < d[1], hands_pos[0], hands_pos[1])
    return jnp.where((h - elbow) @ lateral > 0, -1.0, 1.0)


def make_rollout(scene: Scene, geo: scenario.Geometry, rs: RolloutSpec) -> Callable:
    """A pure function (params, scenario, variation, key) -> (Carry, Trajectory) for one rollout.

    ``scene`` is the controller's (nominal) model; the simulated one is it with the ModelVariation applied.
    """
    if abs(float(scene.mj.opt.timestep) - DT) > 1e-12:
        raise ValueError(f"the scene's timestep must be {DT} s, got {scene.mj.opt.timestep}")
    ids = scene.ids
    q_lo, q_hi = (jnp.asarray(x) for x in scene.mj.jnt_range[:7].T)
    gravity = jnp.asarray(scene.mj.opt.gravity, float)
    pat_quat = jnp.asarray(geo.patient_quat, float)
    neck_R = jnp.asarray(geo.patient_R, float)

    def cycle(carry: Carry, sp: StudyParams, sc: scenario.Scenario, mx_sim, key):
        d, k = carry.d, carry.k
        t = k.astype(float) * DT
        q, qd = d.qpos[:7], d.qvel[:7]
        dec = dynamics.decouple(scene, q, qd)
        kin = dec.kin

        # the humans
        neck_p = jnp.asarray(geo.patient_p, float) + neck_R @ scenario.patient_offset(sc, t)
        left, right, w_g, grasp_target, doc = scenario.hands(sc, geo, t, kin.p, carry.doc)
        hands_pos = (left, right)
        hand_links = [scenario.hand_link_distance(geo, kin, h) for h in hands_pos]
        f_probe, tau_link, f_grasp, f_link = scenario.interaction_torque(sc, kin, qd, t, hand_links, w_g, grasp_target)
        com = kin.frames_p[-1] + kin.frames_R[-1] @ jnp.asarray(scene.mj.body_ipos[ids.probe_body], float)
        xfrc = jnp.concatenate([f_probe, jnp.cross(kin.p - com, f_probe)])  # at the TCP, as MuJoCo wants it at the COM

        # sensing
        k_ft, k_cam = jax.random.split(jax.random.fold_in(key, k))
        f_E, F_1e = sensing.ft_wrench(scene, d.sensordata, kin.R, scene.probe_mass, gravity)
        f_z_true = f_E[2]
        alpha = DT / (DT + 1.0 / (2 * np.pi * sp.ft_cutoff))  # first-order low-pass, as F/T drivers do
        f_E = carry.ft[:3] + alpha * (f_E + sp.ft_noise * jax.random.normal(k_ft, (3,)) - carry.ft[:3])
        F_1e = F_1e.at[:3].set(-kin.R @ f_E)
        # external torque of the last step: contacts, link pushes, and the probe force (J1 of now, 1 ms later)
        tau_e_true = d.qfrc_constraint[:7] + d.qfrc_applied[:7] + kin.J1[:3].T @ d.xfrc_applied[ids.probe_body, :3]
        tau_e = tau_e_true if rs.ideal_tau_e else carry.obs.r
        cam = sensing.camera_step(carry.cam, _camera_truth(kin, hands_pos, hand_links, neck_p, neck_R), k, t, k_cam,
                                  sp.camera_noise, rs.camera_period, rs.camera_latency)
        d_h, d_b, d_p = cam.held[0], cam.held[1], cam.held[2:]

        # intention → stiffness and mode
        fa = factors.factors(d_h, d_b, d_p, f_E[2], tau_e, kin.J1, F_1e, sp.factors)
        K1_t, K2_t = factors.stiffness(factors.hard(fa, sp.thresholds, sp.hard_switch), sp.controller.K1g,
                                       sp.controller.K2g, sp.paper_law)
        ms, des = modes.step(carry.mode, fa, sp.thresholds, sp.modes, sc.path, p=kin.p, R=kin.R, q1=q[0],
                             neck_p=neck_p, neck_R=neck_R, t=t, side=_avoid_side(geo, kin, hands_pos), dt=DT)
        x1_err = ctl.pose_error(kin.p, kin.R, des.p, des.R)
        ts, _ = tank.step(carry.tank, sp.tank, K1_t, K2_t, x1_err, q[0] - des.q1, carry.p_diss, DT)
        info = ctl.torque(dec, qd, q[0], des, ts.K1, ts.K2, sp.controller, tau_e, rs.inertia_damping)
        v_rel = kin.J1 @ qd - des.v
        p_diss = v_rel @ info.D1 @ v_rel + info.D2 * qd[0] ** 2

        H = tank.storage(qd, kin.M, ts.K1, info.x1_err, ts.K2, info.x2_err, ts.energy, sp.tank.enabled)
        E_port = carry.E_port + DT * (qd @ tau_e_true)
        tau_jump = jnp.max(jnp.abs(info.tau - carry.tau_prev))  # [N m] in one cycle
        tau_rate = tau_jump / DT
        changed = (ms.mode != carry.mode.mode) & (k > 0)

        mocap_pos = d.mocap_pos.at[ids.patient_mocap].set(neck_p)
        mocap_pos = mocap_pos.at[ids.hand_mocap[0]].set(left).at[ids.hand_mocap[1]].set(right)
        mocap_quat = d.mocap_quat.at[ids.patient_mocap].set(pat_quat)
        d = d.replace(ctrl=info.tau, mocap_pos=mocap_pos, mocap_quat=mocap_quat,
                      qfrc_applied=d.qfrc_applied.at[:7].set(tau_link),
                      xfrc_applied=d.xfrc_applied.at[ids.probe_body].set(xfrc))
        d = mjx.step(mx_sim, d)
        obs = sensing.observer_step(carry.obs, dec, qd, info.tau, sp.observer_gain, DT)

        new = Carry(d=d, mode=ms, tank=ts, obs=obs, cam=cam, doc=doc, tau_prev=info.tau, p_diss=p_diss,
                    E_port=E_port, ft=jnp.concatenate([f_E, F_1e[3:]]), k=k + 1)
        rec = dict(
            t=t, mode=ms.mode, a=jnp.stack(list(fa)), K1=ts.K1, K2=ts.K2, x1_err=info.x1_err, x2_err=info.x2_err,
            p=kin.p, p_d=des.p, f_z=f_E[2], f_contact=f_z_true, t_p=ms.t_p, tank=ts.energy, H=H, E_port=E_port,
            tau=info.tau, q1=q[0], f_z_peak=f_z_true, tau_rate_peak=jnp.where(k > 0, tau_rate, 0.0),
            tau_jump_peak=jnp.where(changed, tau_jump, 0.0),
            link_force_peak=f_link, grasp_force=f_grasp,
            over_limit_cycles=(f_z_true > rs.force_limit).astype(jnp.int32),
            sat_cycles=(info.saturation > 0).astype(jnp.int32),
            transitions=changed.astype(jnp.int32),
            nonfinite=~(jnp.all(jnp.isfinite(d.qpos)) & jnp.all(jnp.isfinite(d.qvel))),
            limit=jnp.any((q < q_lo - 0.01) | (q > q_hi + 0.01)),
            qpos=carry.d.qpos, mocap_pos=mocap_pos,
        )
        return new, rec

    peak = {"f_z_peak", "tau_rate_peak", "tau_jump_peak", "link_force_peak", "nonfinite", "limit"}
    count = {"over_limit_cycles", "sat_cycles", "transitions"}
    mean = {"grasp_force"}
    n_win = rs.steps // rs.stride

    def accumulate(acc: dict, rec: dict, first: jax.Array) -> dict:
        """Window aggregate after one more cycle (``first``: the cycle opens a new window)."""
        out = {}
        for name, x in rec.items():
            if name in peak:
                out[name] = jnp.where(first, x, jnp.maximum(acc[name], x))
            elif name in count:
                out[name] = jnp.where(first, x, acc[name] + x)
            elif name in mean:  # summed here, divided by the stride at the end
                out[name] = jnp.where(first, x, acc[name] + x)
            else:
                out[name] = x
        return out

    def rollout(sp: StudyParams, sc: scenario.Scenario, var: scenario.ModelVariation, key):
        """One flat lax.scan over all cycles; each cycle folds its record into the current window's row of
        the Trajectory buffers, which live in the carry (nested scans run ~20× slower per cycle on the CPU
        backend: measured, and unrolling the inner one compiles for minutes)."""
        mx_sim = scenario.apply_variation(scene, var)
        carry0 = initial(sp)
        rec0 = jax.eval_shape(lambda c: cycle(c, sp, sc, mx_sim, key)[1], carry0)
        bufs = {n: jnp.zeros((n_win,) + x.shape, x.dtype) for n, x in rec0.items()}

        def body(state, _):
            carry, acc, bufs = state
            k = carry.k
            if rs.grad_window:
                cut = (k % rs.grad_window) == 0
                carry = jax.tree_util.tree_map(lambda x: jnp.where(cut, jax.lax.stop_gradient(x), x), carry)
            new, rec = cycle(carry, sp, sc, mx_sim, key)
            acc = accumulate(acc, rec, (k % rs.stride) == 0)
            w = k // rs.stride
            bufs = {n: b.at[w].set(acc[n]) for n, b in bufs.items()}
            return (new, acc, bufs), None

        acc0 = {n: jnp.zeros(x.shape, x.dtype) for n, x in rec0.items()}
        (final, _, bufs), _ = jax.lax.scan(jax.checkpoint(body) if rs.remat else body, (carry0, acc0, bufs), None,
                                           length=rs.steps)
        bufs["grasp_force"] = bufs["grasp_force"] / rs.stride
        return final, Trajectory(**bufs)

    def initial(sp: StudyParams):
        d = init_data(scene)
        d = d.replace(mocap_pos=d.mocap_pos.at[ids.patient_mocap].set(jnp.asarray(geo.patient_p, d.qpos.dtype)))
        q, qd = d.qpos[:7], d.qvel[:7]
        dec = dynamics.decouple(scene, q, qd)
        kin = dec.kin
        hands_pos = (jnp.asarray(geo.park[0]), jnp.asarray(geo.park[1]))
        hand_links = [scenario.hand_link_distance(geo, kin, h) for h in hands_pos]
        truth = _camera_truth(kin, hands_pos, hand_links, jnp.asarray(geo.patient_p, float), neck_R)
        fa = factors.factors(truth[0], truth[1], truth[2:], jnp.asarray(0.0, float), jnp.zeros(7), kin.J1, jnp.zeros(6),
                             sp.factors)
        K1, K2 = factors.stiffness(fa, sp.controller.K1g, sp.controller.K2g, sp.paper_law)
        return Carry(d=d, mode=modes.init_state(kin.p, kin.R, q[0]), tank=tank.init(sp.tank, K1, K2),
                     obs=sensing.observer_init(dec, qd), cam=sensing.camera_init(truth), doc=scenario.doctor_init(),
                     tau_prev=kin.g, p_diss=jnp.zeros(()), E_port=jnp.zeros(()), ft=jnp.zeros(6),
                     k=jnp.int32(0))

    return rollout


class Batch(NamedTuple):
    """Inputs of a batch of rollouts, stacked on axis 0."""

    scenarios: scenario.Scenario
    variations: scenario.ModelVariation
    keys: jax.Array


def make_batch(cfg: Config, geo: scenario.Geometry, n: int, seed: int, first: int = 0) -> Batch:
    """Rollouts first..first+n−1 of ``seed``: rollout i draws its scenario, model variation and sensor noise
    from fold_in(PRNGKey(seed), i), so any subset of a batch can be recomputed alone."""
    base = jax.random.PRNGKey(seed)
    keys = jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(first, first + n))
    k_sc, k_model, k_noise = (jax.vmap(lambda k, j=j: jax.random.fold_in(k, j))(keys) for j in range(3))
    scenarios = jax.vmap(lambda k: scenario.sample_scenario(k, cfg, geo))(k_sc)
    if cfg.scenario.randomize_model:
        variations = jax.vmap(scenario.randomize)(k_model)
    else:
        variations = jax.vmap(lambda _: scenario.nominal_variation())(k_model)
    return Batch(scenarios=scenarios, variations=variations, keys=k_noise)


def take(batch: Batch, i: int) -> tuple:
    """(scenario, variation, key) of rollout i of the batch."""
    return jax.tree_util.tree_map(lambda x: x[i], (batch.scenarios, batch.variations, batch.keys))


_JITTED: dict = {}  # (id(rollout), strategy) -> (rollout, jitted): one compile per rollout function and form


def jitted(rollout: Callable, strategy: str) -> Callable:
    """The jitted form of a rollout function, cached so every batch, run and sweep of one RolloutSpec in a
    process shares one compile.  "vmap": (sps, scenarios, variations, keys) with a leading item axis on
    each; "loop": the same for one item.  Both return the Trajectory only."""
    key = (id(rollout), strategy)
    if key not in _JITTED:
        f = lambda sp, sc, var, k: rollout(sp, sc, var, k)[1]
        _JITTED[key] = (rollout, jax.jit(jax.vmap(f) if strategy == "vmap" else f))
    return _JITTED[key][1]


_ROLLOUTS: dict = {}


def for_spec(scene: Scene, rs: RolloutSpec) -> tuple[scenario.Geometry, Callable]:
    """(geometry, rollout function) of ``scene`` and ``rs``, made once per process (so its jitted forms
    compile once)."""
    key = (id(scene), rs)
    if key not in _ROLLOUTS:
        geo = scenario.geometry(scene)
        _ROLLOUTS[key] = (scene, geo, make_rollout(scene, geo, rs))
    return _ROLLOUTS[key][1:]


def resolve_strategy(strategy: str) -> str:
    if strategy == "auto":
        return "loop" if jax.default_backend() == "cpu" else "vmap"
    if strategy not in ("vmap", "loop"):
        raise ValueError(f"unknown strategy {strategy!r}; use 'auto', 'vmap' or 'loop'")
    return strategy


def broadcast_params(sp: StudyParams, n: int) -> StudyParams:
    """The same StudyParams for n items (a leading axis of size n on every leaf)."""
    return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n, *jnp.shape(x))), sp)


def batch_sharding(devices=None):
    """A NamedSharding that splits axis 0 over ``devices`` (default: all local and remote JAX devices)."""
    devices = list(devices) if devices is not None else jax.devices()
    mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))


def to_host(x: jax.Array) -> np.ndarray:
    """The whole of a (possibly sharded) array as NumPy, on every process: with several processes
    (``jax.distributed``), each holds only its devices' shards and they are gathered first."""
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)


def run_items(rollout: Callable, sps: StudyParams, batch: Batch, *, strategy: str = "auto",
              progress: Callable[[int, int], None] | None = None, devices=None, pad_to: int | None = None
              ) -> Trajectory:
    """Runs item i = (sps[i], batch[i]) for every i and stacks the Trajectories on axis 0 (NumPy arrays).

    strategy: "vmap" (one batched program, its item axis sharded over ``devices`` — all JAX devices by
    default, those of every process under ``jax.distributed`` — with ``jax.sharding``: the way on GPUs;
    every process gets the whole result), "loop" (one compiled unbatched rollout dispatched per
    item from a thread per CPU core, items placed round-robin on the devices: the fastest on CPUs, where a
    vmapped mjx.step runs ~100× slower per environment, DESIGN §6), or "auto" (vmap on GPU/TPU, loop on CPU).
    pad_to: (vmap) pad the item axis to this size so batches of varying size share one compile.
    """
    n = batch.keys.shape[0]
    strategy = resolve_strategy(strategy)
    devices = list(devices) if devices is not None else jax.devices()
    args = (sps, batch.scenarios, batch.variations, batch.keys)
    if strategy == "vmap":
        size = max(n, pad_to or 0)
        size += (-size) % len(devices)  # the sharded axis divides evenly
        args = jax.tree_util.tree_map(
            lambda x: np.concatenate([np.asarray(x), np.repeat(np.asarray(x)[-1:], size - n, 0)]), args)
        args = jax.device_put(args, batch_sharding(devices))
        traj = jax.tree_util.tree_map(lambda x: to_host(x)[:n], jitted(rollout, "vmap")(*args))
        if progress:
            progress(n, n)
        return traj
    f = jitted(rollout, "loop")
    results: list = [None] * n
    done = [0]

    def one(i):
        item = jax.device_put(jax.tree_util.tree_map(lambda x: x[i], args), devices[i % len(devices)])
        results[i] = jax.tree_util.tree_map(np.asarray, f(*item))
        done[0] += 1
        if progress:
            progress(done[0], n)

    one(0)  # compiles once, before the threads start
    with ThreadPoolExecutor(max_workers=max(1, min(os.cpu_count() or 1, n - 1))) as pool:
        list(pool.map(one, range(1, n)))
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *results)


def run_batch(rollout: Callable, sp: StudyParams, batch: Batch, **kw) -> Trajectory:
    """Every rollout of the batch under the same StudyParams (see run_items for the keywords)."""
    return run_items(rollout, broadcast_params(sp, batch.keys.shape[0]), batch, **kw)
