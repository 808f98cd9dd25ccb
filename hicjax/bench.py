"""Throughput of (a) a bare mjx.step with zero torque and (c) the full closed-loop cycle, per batch size.

``python -m hicjax.bench --batch 1 8 --steps 200`` prints env-steps/s and the ratio of (c) to (a) measured
in the same process; compile time is reported apart; each timing is the median of ``--repeat`` runs after
a warm-up, synchronized with block_until_ready.  Batches run as one vmapped program (``--strategy vmap``)
or, batch size 1 only, unbatched.

Notes (CPU, 2 cores, jax 0.10.2, mujoco-mjx 3.17.0; measured in this project):
* mjx.kinematics called on its own (outside mjx.step) took ~10 ms per call; our own serial-chain
  kinematics of the arm (dynamics.kinematics) takes ~50 µs and matches native MuJoCo to 1e-15.
* A lax.scan nested inside another lax.scan ran the closed loop ~30× slower per cycle (15 ms vs 0.5 ms);
  the rollout is therefore one flat scan writing each cycle into its window's row of the Trajectory.
* Passing a whole mjx.Model as a traced jit argument slowed the cycle ~3×; only the randomized fields
  travel (scenario.ModelVariation), the rest of the model stays a compile-time constant.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import jax
import jax.numpy as jnp

from hicjax import config, rollout, scenario
from hicjax.scene import init_data, load_scene, mjx


def _time(fn, args, repeat):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        runs.append(time.perf_counter() - t0)
    return compile_s, statistics.median(runs)


def bench(batches, steps, repeat=3):
    scene = load_scene()
    cfg = config.load(overrides={"scenario.duration": steps * rollout.DT, "run.stride": 10})
    geo = scenario.geometry(scene)
    rs = rollout.spec(cfg)
    sp = config.study_params(cfg)
    ro = rollout.make_rollout(scene, geo, rs)
    rows = []
    for n in batches:
        d0 = jax.vmap(lambda _: init_data(scene))(jnp.arange(n))
        bare = jax.jit(jax.vmap(lambda d: jax.lax.scan(lambda d, _: (mjx.step(scene.mx, d), None), d, None,
                                                        length=rs.steps)[0].qpos))
        c_a, t_a = _time(bare, (d0,), repeat)
        b = rollout.make_batch(cfg, geo, n, 0)
        loop = jax.jit(jax.vmap(lambda sc, var, k: ro(sp, sc, var, k)[1].f_z))
        c_c, t_c = _time(loop, (b.scenarios, b.variations, b.keys), repeat)
        row = {"batch": n, "steps": rs.steps, "bare_env_steps_per_s": n * rs.steps / t_a,
               "closed_loop_env_steps_per_s": n * rs.steps / t_c, "ratio_closed_to_bare": t_a / t_c,
               "compile_bare_s": c_a, "compile_closed_s": c_c, "device": str(jax.devices()[0])}
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hicjax.bench", description=__doc__.split("\n")[0])
    p.add_argument("--batch", type=int, nargs="+", default=[1, 8])
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", default=None, help="write the rows to this file")
    a = p.parse_args(argv)
    rows = bench(a.batch, a.steps, a.repeat)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(rows, fh, indent=2)


if __name__ == "__main__":
    main()
