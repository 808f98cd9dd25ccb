"""``hicjax bench`` (also ``python -m hicjax.bench``): throughput and memory of the simulation, per batch size.

In one process, for each batch size and execution strategy, it measures env-steps per second of
  (a) ``bare``       a scan of mjx.step with zero torque (the physics alone),
  (b) ``controller`` the controller alone — dynamics.decouple (M, J1, C, J̇, Z2, J̄, Λ, μ) and the law — on
                     sampled arm states (no physics),
  (c) ``closed``     the full closed-loop cycle of a rollout (sensing, factors, modes, tank, law, mjx.step), of
                     whose record only ᴱf_z is returned, so XLA drops the rest of the record and its folds,
  (c') ``sweep``     the program a sweep runs: the same rollout returning its record folded over the whole
                     rollout (every field's accumulator and energy book kept, ``RolloutSpec.fold``); give it a
                     horizon that reaches the neck (--steps 3000: the start-up recovery lands at ≈ 1.7 s),
  (c'') ``record``   the same rollout returning its record in windows of 10 cycles (``hicjax run``'s program; a
                     sweep's before its record was folded),
  (d) ``grad_fwd``, ``grad_rev``  one gradient of a tuning objective (two parameters, K1g and K2g) through a
                     rollout of the same horizon, forward and reverse engine, per simulated step,
and, on a CPU, (e) ``reference``: the float64 NumPy law on native MuJoCo (hicjax.control.reference.regulate: the law
regulating a pose, mj_step at 1 kHz), one environment per core — the alternative a CPU user would pick; it
runs the law and the physics only, no sensing, factors or modes, so it flatters the reference.  Each figure is the median of ``--repeat`` timed
runs after a warm-up (the warm-up's extra time is the compile time, reported apart), synchronized with
block_until_ready; its ratio to (a) of the same batch and strategy is printed.  Memory is the compiled
program's (XLA memory analysis: arguments + outputs + temporaries, × the number of concurrent programs).

Strategies (docs/design.md, execution): ``vmap`` one batched program (GPUs); ``loop`` one compiled unbatched program
dispatched per environment from a thread per core (CPUs); ``loop1`` the same from a single thread.

The measurements made with it, and what each change to the code gained, are in docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import numpy as np

from hicjax.core import config
from hicjax.core.helpers import check_output_path, positive_int
from hicjax.core.world import BATCH_AXIS
from hicjax.sim import dynamics
from hicjax.sim.scene import init_data, load_scene, mjx
from hicjax.control import controller as ctl, robot
from hicjax.cycle.plan import make_plan
from hicjax.study import tables
from hicjax.tuning import engines, tunespec

KINDS = ("bare", "controller", "closed", "sweep", "record", "grad_fwd", "grad_rev", "reference")


def _program_bytes(jitted, args) -> int | None:
    ma = jitted.lower(*args).compile().memory_analysis()
    return None if ma is None else int(ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes)


class _Runner:
    """Runs fn over a stacked batch of inputs with one strategy; ``call()`` blocks until all are done."""

    def __init__(self, fn, inputs, strategy: str, jit: bool = True):
        self.n = jax.tree_util.tree_leaves(inputs)[0].shape[0]
        self.strategy = strategy
        if strategy == "vmap":
            self.f = jax.jit(jax.vmap(fn, axis_name=BATCH_AXIS)) if jit else fn
            self.args = inputs
            self.concurrent = 1
        else:
            self.f = jax.jit(fn) if jit else fn
            self.items = [jax.tree_util.tree_map(lambda x, i=i: x[i], inputs) for i in range(self.n)]
            self.args = self.items[0]
            self.concurrent = 1 if strategy == "loop1" else min(os.cpu_count() or 1, self.n)
        self.pool = ThreadPoolExecutor(self.concurrent) if strategy == "loop" and self.concurrent > 1 else None

    def call(self):
        if self.strategy == "vmap":
            return jax.block_until_ready(self.f(*self.args))
        run = lambda it: jax.block_until_ready(self.f(*it))
        return list(self.pool.map(run, self.items)) if self.pool else [run(it) for it in self.items]

    def memory(self):
        if not hasattr(self.f, "lower"):
            return None
        b = _program_bytes(self.f, self.args)
        return None if b is None else b * self.concurrent


def _time(runner: _Runner, repeat: int) -> tuple[float, float]:
    t0 = time.perf_counter()
    runner.call()
    first = time.perf_counter() - t0
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        runner.call()
        runs.append(time.perf_counter() - t0)
    med = statistics.median(runs)
    return max(first - med, 0.0), med


def _sampled_states(scene, n: int, steps: int, seed: int = 0):
    """(n, steps, 7) joint positions and velocities within the limits around home."""
    r = np.random.default_rng(seed)
    lo, hi = scene.mj.jnt_range[:7].T
    q = np.clip(np.array(scene.q_home) + r.uniform(-0.5, 0.5, (n, steps, 7)), lo + 0.05, hi - 0.05)
    return jnp.asarray(q, float), jnp.asarray(r.uniform(-1.0, 1.0, (n, steps, 7)), float)


def programs(steps: int, overrides: dict | None = None):
    """The plan of the default config (with ``overrides``) at this horizon, and the single-environment
    functions of (a)–(c)."""
    dt = float(load_scene().mj.opt.timestep)
    pl = make_plan(config.load(overrides={**(overrides or {}), "scenario.duration": steps * dt, "run.stride": 10}))
    scene = pl.scene
    sp, params, tau_max = pl.params, pl.params.controller, jnp.asarray(scene.tau_max)
    kin0 = dynamics.kinematics(scene, jnp.asarray(scene.q_home))
    des = ctl.Desired(p=kin0.p, R=kin0.R, v=jnp.zeros(6), a=jnp.zeros(6), q1=jnp.asarray(scene.q_home[0]))

    def bare(d):
        return jax.lax.scan(lambda d, _: (mjx.step(scene.mx, d), None), d, None, length=steps)[0].qpos

    def controller(qs, qds):
        def one(acc, x):
            q, qd = x
            info = ctl.torque(dynamics.decouple(scene, q, qd), qd, q[0], des, params.K1g, params.K2g, params,
                              inertia_damping=False)
            return acc + robot.saturate(info.tau_cmd, tau_max)[0], None
        return jax.lax.scan(one, jnp.zeros(7), (qs, qds))[0]

    def closed(sc, var, k):
        return pl.rollout(sp, sc, var, k)[1].f_z

    folded = make_plan(pl.cfg, fold=True)

    def sweep(sc, var, k):  # the program a sweep runs: every record field folded over the rollout, books kept
        return folded.rollout(sp, sc, var, k)[1]

    def record(sc, var, k):  # hicjax run's program, and a sweep's before 2026-12-24: the record in windows of 10
        return pl.rollout(sp, sc, var, k)[1]

    return pl, {"bare": bare, "controller": controller, "closed": closed, "sweep": sweep, "record": record}


def _tune_spec(pl, overrides: dict | None = None) -> tunespec.Tune:
    """A tuning objective over the default scenario mix for the gradient rows, of the plan's horizon."""
    over = {**(overrides or {}), "scenario.duration": pl.cfg.scenario.duration, "run.stride": 10}
    return tunespec.Tune({"overrides": over,
                      "params": {"controller.K1g": {"bounds": [0.25, 4.0]}, "controller.K2g": {"bounds": [5.0, 500.0]}},
                      "weights": {"force_err": 1.0, "rate_margin": 1.0, "incomplete": 1.0}})


def _runner(kind: str, strategy: str, n: int, steps: int, pl, progs: dict, inputs: dict, tu) -> _Runner:
    """The runner of one kind at batch n; the reference is NumPy (not jitted), as is the CPU forward engine."""
    scene = pl.scene
    if kind == "reference":
        from hicjax.control import reference

        K1, K2 = np.asarray(pl.params.controller.K1g, float), float(pl.params.controller.K2g)
        q0 = np.array(scene.q_home) + 0.1
        return _Runner(lambda i: reference.regulate(scene.mj, scene.ids.tcp_site, q0, steps, K1, K2,
                                                    q_target=np.array(scene.q_home)), (np.arange(n),), strategy, jit=False)
    if kind in ("grad_fwd", "grad_rev"):
        grad, _ = engines.gradient_fn(tu, "forward" if kind == "grad_fwd" else "reverse",
                                        "vmap" if strategy == "vmap" else "loop")
        z = tu.z0()
        # the forward engine on the CPU is a host loop over jvps: not one jittable function
        return _Runner(lambda sc, var, k: grad(z, sc, var, k)[2], inputs["closed"], strategy, jit=strategy == "vmap")
    return _Runner(progs[kind], inputs[kind], strategy)


def _skip(kind: str, strategy: str, n: int, backend: str, grad_batches, physics: str = "jax") -> str:
    """Why a measurement is not made ("" when it is)."""
    if physics == "warp" and kind not in ("bare", "closed", "sweep", "record"):
        return "MuJoCo Warp runs the physics only, forward"
    if physics == "warp" and kind == "bare" and strategy != "vmap":
        return "MuJoCo Warp's bare step is measured vmapped (its batched Data does not split per environment)"
    if kind == "reference" and (backend != "cpu" or strategy == "vmap"):
        return "the NumPy reference runs on a CPU, one environment per core"
    if kind in ("grad_fwd", "grad_rev") and n not in grad_batches:
        return "not a gradient batch size"
    if strategy == "vmap" and backend == "cpu" and n > 8 and kind != "controller":
        return (f"skipping {kind} batch {n} vmap on the CPU (a vmapped mjx.step runs ~100x slower per environment "
                "there; use --strategy loop)")
    return ""


def _measure(kind, strategy, n, steps, pl, progs, inputs, tu, repeat, backend, grad_batches, physics, device,
             log) -> dict | None:
    """One row (None when the measurement is not made; {"error": ...} when it failed)."""
    why = _skip(kind, strategy, n, backend, grad_batches, physics)
    if why:
        if why.startswith("skipping"):
            log(why)
        return None
    runner = _runner(kind, strategy, n, steps, pl, progs, inputs, tu)
    head = {"kind": kind, "physics": physics, "batch": n, "strategy": strategy}
    try:
        compile_s, t = _time(runner, repeat)
        mem = runner.memory()
    except Exception as e:  # noqa: BLE001 — e.g. out of device memory at a large batch: record and go on
        log(f"{kind} ({physics}) batch {n} {strategy}: failed: {type(e).__name__}: {str(e).splitlines()[0][:200]}")
        return {**head, "error": str(e).splitlines()[0]}
    finally:
        if runner.pool:
            runner.pool.shutdown()
    return {**head, "steps": steps, "env_steps_per_s": n * steps / t, "s_per_call": t, "compile_s": compile_s,
            "memory_bytes": mem, "device": device}


def bench(batches, steps: int = 200, repeat: int = 3, strategies=None, kinds=KINDS, grad_batches=None,
          log=print, overrides: dict | None = None, physics=("jax",)) -> list[dict]:
    """Rows of measurements (dicts); see the module docstring.  ``overrides``: config keys of the measured
    rollouts (the default config otherwise); ``physics``: MJX's implementations to measure the physics and the
    closed loop with (run.physics), each row's ratio against the first's bare step of its batch."""
    backend = jax.default_backend()
    strategies = strategies or (["loop", "vmap"] if backend == "cpu" else ["vmap"])
    grad_batches = set(grad_batches if grad_batches is not None else batches)
    plans = {ph: programs(steps, {**(overrides or {}), "run.physics": ph}) for ph in physics}
    tu = (_tune_spec(plans["jax"][0], overrides) if {"grad_fwd", "grad_rev"} & set(kinds) and "jax" in plans
          else None)
    rows = []
    device = str(jax.devices()[0]) + f" ×{jax.device_count()}"
    for n in batches:
        pl0 = plans[physics[0]][0]
        b = pl0.batch(n, 0)
        rollouts = (b.scenarios, b.variations, b.keys)
        shared = {"controller": _sampled_states(pl0.scene, n, steps), "closed": rollouts, "sweep": rollouts,
                  "record": rollouts}
        inputs = {ph: {**shared, "bare": (jax.vmap(lambda _: init_data(pl.scene, worlds=n))(jnp.arange(n)),)}
                  for ph, (pl, _) in plans.items()}
        for strategy in strategies:
            base = None  # [env-steps/s] the first physics' bare step at this batch and strategy
            for ph, (pl, progs) in plans.items():
                for kind in kinds:
                    row = _measure(kind, strategy, n, steps, pl, progs, inputs[ph], tu, repeat, backend,
                                   grad_batches, ph, device, log)
                    if row is None:
                        continue
                    if kind == "bare" and base is None and "error" not in row:
                        base = row["env_steps_per_s"]
                    if "error" not in row:
                        row["ratio_to_bare"] = row["env_steps_per_s"] / base if base else None
                        log(tables.bench_line(row))
                    rows.append(row)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="hicjax bench", description=__doc__.split("\n")[0])
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="config overrides of the measured rollouts, e.g. modes.switching=hard")
    p.add_argument("--batch", type=positive_int, nargs="+", default=None,
                   help="batch sizes (default: 1 2 on a CPU, 1024 8192 32768 on a GPU)")
    p.add_argument("--steps", type=int, default=200, help="simulated steps per environment (1 ms each)")
    p.add_argument("--repeat", type=int, default=3, help="timed runs per figure (the median is reported)")
    p.add_argument("--strategy", nargs="+", choices=("vmap", "loop", "loop1"), default=None,
                   help="execution strategies (default: loop vmap on a CPU, vmap on a GPU)")
    p.add_argument("--kind", nargs="+", choices=KINDS, default=list(KINDS), help="what to measure")
    p.add_argument("--grad-batch", type=positive_int, nargs="+", default=None,
                   help="batch sizes for the gradient rows (default: the smallest two of --batch)")
    p.add_argument("--physics", nargs="+", choices=("jax", "warp"), default=["jax"],
                   help="MJX implementations for the bare and closed-loop rows (warp: MuJoCo Warp, needs warp-lang); "
                        "ratios are to the first one's bare step")
    p.add_argument("--json", default=None, help="write the rows to this file")
    a = p.parse_args(argv)
    if a.steps < 10 or a.repeat < 1:
        p.error("--steps must be >= 10 and --repeat >= 1")
    if a.json:
        try:
            check_output_path(a.json, "--json", file=True)  # the rows are written at the end: refuse a bad path now
        except ValueError as e:
            p.error(str(e))
    gpu = jax.default_backend() != "cpu"
    batches = a.batch or ([1024, 8192, 32768] if gpu else [1, 2])
    grad_batches = a.grad_batch if a.grad_batch is not None else sorted(batches)[:2]
    print(f"hicjax bench on {jax.devices()[0]} (×{jax.device_count()}), jax {jax.__version__}, {a.steps} steps",
          flush=True)
    try:
        overrides = config.parse_overrides(a.overrides)
        config.load(overrides=overrides)  # validated before anything is compiled
    except config.ConfigError as e:
        p.error(str(e))
    rows = bench(batches, a.steps, a.repeat, a.strategy, a.kind, grad_batches, log=lambda s: print(s, flush=True),
                 overrides=overrides, physics=tuple(a.physics))
    print(tables.bench_table(rows))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
