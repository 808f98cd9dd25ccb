"""The ``hicjax`` command line: run, sweep, tune, bench, render, view, report, scene.

Config keys can be overridden after the config (run) or the spec (sweep, tune, bench) as KEY=VALUE, each value
read as YAML and validated like a key of a YAML file: ``hicjax run controller.K2g=80 modes.switching=hard``."""

from __future__ import annotations

import argparse
import json
import os
import sys

from hicjax import cli_results
from hicjax.core.helpers import atomic_write, check_output_path, nonnegative_int, positive_float, positive_int


def _cmd_scene(args: argparse.Namespace) -> int:
    from hicjax.sim.scene import load_scene, summary

    scene = load_scene(args.scene)
    info = summary(scene)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"hicjax scene: {info['arm_dofs']} arm DOFs ({info['total_dofs']} in all)")
    print("link masses [kg]: " + ", ".join(f"{k} {v:.3f}" for k, v in info["link_masses_kg"].items()))
    print(f"moving mass [kg]: arm {info['arm_moving_mass_kg']:.3f} + probe {info['probe_mass_kg']:.3f}")
    print("torque limits [N m]: " + ", ".join(f"{x:g}" for x in info["torque_limits_Nm"]))
    print("joint limits [rad]: " + ", ".join(f"[{a:g}, {b:g}]" for a, b in info["joint_limits_rad"]))
    nt = info["neck_tissue"]
    print(f"neck tissue (the probe–neck contact): {nt['stiffness_N_per_m']:g} N/m × the rollout's neck stiffness, "
          f"damping scenario.neck_damping, friction {nt['friction']:g} (regularized below "
          f"{nt['slip_velocity_m_per_s'] * 1e3:g} mm/s)")
    print(f"timestep: {info['timestep_s'] * 1e3:g} ms ({1 / info['timestep_s']:g} Hz); solver {info['solver']}")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()))
    print("JAX devices: " + ", ".join(info["devices"]))
    return 0


def _out(args, command: str, name: str) -> str:
    """--out, or the default directory: runs/NAME-TIMESTAMP (made unique) for a run; runs/COMMAND-NAME for a
    sweep or a tuning run, which rerunning the same command resumes."""
    import datetime

    from hicjax.core.helpers import unique_path

    if args.out:
        check_output_path(args.out, "--out")
        return args.out
    if command == "run":
        return unique_path(os.path.join("runs", f"{name}-{datetime.datetime.now():%Y%m%d-%H%M%S}"))
    return os.path.join("runs", f"{command}-{name}")


def _split_config(items: list[str]) -> tuple[str | None, dict]:
    """`hicjax run [CONFIG] [KEY=VALUE ...]`: the config file (the first item, if it has no '=') and the
    overrides."""
    from hicjax.core import config

    path = items[0] if items and "=" not in items[0] else None
    return path, config.parse_overrides(items[1:] if path else items)


def _cmd_run(args: argparse.Namespace) -> int:
    from hicjax.core import config
    from hicjax.study import experiment, tables
    from hicjax.core.helpers import Progress

    path, overrides = _split_config(args.items)
    if args.rollouts is not None:
        overrides["run.rollouts"] = args.rollouts
    if args.seed is not None:
        overrides["run.seed"] = args.seed
    cfg = config.load(path, overrides)
    name = os.path.splitext(os.path.basename(path))[0] if path else "default"
    out = _out(args, "run", name)
    figure = "experiment2" if name == "experiment2" else "experiment1"
    note = f"hicjax run {path or '(embedded default)'}" + "".join(f" {k}={v!r}" for k, v in overrides.items())
    progress = None if args.json else Progress(f"hicjax run {name}")  # quiet under --json and off a terminal
    rows, summary = experiment.run(cfg, out, progress=progress, figure=figure,
                                   force=args.force, note=note)
    if args.json:
        print(json.dumps({"run_directory": out, **summary}, indent=2))
        return 0
    print(tables.summary_table(summary))
    for r in rows:
        if r["failed"]:
            print(f"rollout {r['rollout']} FAILED: {r['failure']} (its metrics are blank in metrics.csv)")
    print(f"run directory: {out}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from hicjax.core import config
    from hicjax.study import sweep, sweepspec, tables
    from hicjax.core.helpers import Progress

    sw = sweepspec.load(args.spec, chunk=args.chunk, rollouts=args.rollouts,
                        overrides=config.parse_overrides(args.overrides))
    name = os.path.splitext(os.path.basename(args.spec))[0]
    out = _out(args, "sweep", name)
    log = (lambda m: print(m, file=sys.stderr)) if args.json else print
    try:
        progress = None if args.json else Progress(f"hicjax sweep {name}")
        summary = sweep.run(sw, out, progress=progress, strategy=args.strategy,
                            force=args.force, log=log)
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished chunks are kept in {out}; rerun the same command to resume",
              file=sys.stderr)
        return 130
    if args.json:
        print(json.dumps({"sweep_directory": out, **summary}, indent=2))
        return 0
    print(tables.best_table(summary))
    per = f", {summary['s_per_item']:.3f} s per rollout" if summary["s_per_item"] else ""
    print(f"{summary['computed_now']} rollouts computed in {summary['wall_time_s']:.1f} s{per}")
    print(f"sweep directory: {out} (points.csv, rollouts.csv, best.yaml, sweep.png; columns: docs/metrics.md)")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from hicjax.core import config
    from hicjax.tuning import tune, tunespec

    tu = tunespec.load(args.spec, overrides=config.parse_overrides(args.overrides), replicate=args.replicate)
    name = os.path.splitext(os.path.basename(args.spec))[0] + (f"-r{args.replicate}" if args.replicate else "")
    out = _out(args, "tune", name)
    try:
        r = tune.tune_and_compare(tu, out, search=not args.no_search, evaluate_=not args.no_eval, force=args.force)
    except KeyboardInterrupt:
        print(f"\ninterrupted: rerun the same command to resume from the last checkpoint in {out}", file=sys.stderr)
        return 130
    from hicjax.tuning.selection import shipped

    res = r["result"]
    best = res["best"]
    print(f"tuning {res['status']} after {res['steps_done']} steps ({res['env_steps']:,} training env-steps) in "
          f"{res['wall_time_s']:.1f} s; best validated: "
          + (f"objective {best['objective']:.5g} after step {best['step']}: {best['values']}" if shipped(best)
             else "the base config (no step beat it on validation: nothing shipped)"))
    print(f"tuning directory: {out} ({'best.yaml: a config for hicjax run / sweep; ' if shipped(best) else ''}"
          f"evaluation.md)")
    return 0 if res["status"] == "done" else 1


def _cmd_contest(args: argparse.Namespace) -> int:
    from hicjax.core import config
    from hicjax.tuning import contest

    overrides = config.parse_overrides(args.overrides)
    problems = [contest.Contest(path, overrides, args.gate) for path in args.specs]  # every spec checked before any compile
    if args.out:
        check_output_path(args.out, "--out")
    root = args.out or os.path.join("runs", "contest")
    results = []
    try:
        for c in problems:
            print(f"contest {c.name}: {c.n_seeds} seeds × {c.methods}, B = {c.budget:,.0f} env-steps "
                  f"(gradient steps {c.grad_steps}, candidates {c.candidates})")
            results.append(contest.run(c, os.path.join(root, c.name), strategy=args.strategy, gate_only=args.gate_only,
                                       force=args.force))
    except KeyboardInterrupt:
        print(f"\ninterrupted: rerun the same command to resume from the last round saved under {root}",
              file=sys.stderr)
        return 130
    rows, text = contest.summarize(results)
    atomic_write(os.path.join(root, "contests.md"), text)
    atomic_write(os.path.join(root, "contests.json"), json.dumps(rows, indent=1))
    print(text + f"contest directory: {root} (per problem: gate.md, contest.md, curves.png; contests.md)")
    return 0


_RENDER_CHILD = """
import os, sys
try:
    import mujoco  # noqa: F401 -- loads the GL backend named by MUJOCO_GL
except Exception as e:
    print(f"hicjax render: error: offscreen rendering failed with MUJOCO_GL={os.environ['MUJOCO_GL']!r} ({e}); "
          "it needs EGL (an NVIDIA driver) or OSMesa (Debian: apt install libosmesa6)", file=sys.stderr)
    sys.exit(2)
from hicjax.cli import main
sys.exit(main())
"""


def versions() -> str:
    """hicjax, jax, mujoco and mujoco-mjx versions and the JAX devices, one line."""
    import importlib.metadata

    import jax
    import mujoco

    import hicjax

    devices = ", ".join(str(d) for d in jax.devices())
    return (f"hicjax {hicjax.__version__} (jax {jax.__version__}, mujoco {mujoco.__version__}, "
            f"mujoco-mjx {importlib.metadata.version('mujoco-mjx')}; devices: {devices})")


class _Version(argparse.Action):
    def __init__(self, option_strings, dest, **kw):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kw)

    def __call__(self, parser, namespace, values, option_string=None):
        print(versions())
        parser.exit()


def compilation_cache() -> str | None:
    """Turns on JAX's persistent compilation cache for every command: $JAX_COMPILATION_CACHE_DIR when set, else
    $XDG_CACHE_HOME/hicjax/jax (~/.cache/hicjax/jax); HICJAX_CACHE=off turns it off.  Returns the directory."""
    if os.environ.get("HICJAX_CACHE", "").lower() in ("off", "0", "no"):
        return None
    import jax

    d = os.environ.get("JAX_COMPILATION_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "hicjax", "jax")
    jax.config.update("jax_compilation_cache_dir", d)
    if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    return d


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    compilation_cache()
    if argv[:1] == ["bench"]:  # its own argument parser (also `python -m hicjax.bench`)
        from hicjax import bench

        return bench.main(argv[1:])
    args = _parser().parse_args(argv)  # bad arguments end here, before anything starts
    if args.command == "render" and "MUJOCO_GL" not in os.environ:
        # mujoco fixes its GL backend when imported (hicjax imports it): start again with the backend chosen
        from hicjax.render import default_backend

        gl = default_backend()
        os.execve(sys.executable, [sys.executable, "-c", _RENDER_CHILD, *argv],
                  {**os.environ, "MUJOCO_GL": gl, "PYOPENGL_PLATFORM": gl})
    if args.distributed:
        import jax

        jax.distributed.initialize(coordinator_address=args.coordinator, num_processes=args.num_processes,
                                   process_id=args.process_id)
    try:
        return args.func(args)
    except (ValueError, OSError, RuntimeError) as e:  # OSError: a file or folder the system refused
        print(f"hicjax {args.command}: error: {e}", file=sys.stderr)
        return 2


def _spec_arguments(p: argparse.ArgumentParser, spec: str, out: str) -> None:
    """A spec command's spec, its overrides, --out and --force."""
    p.add_argument("spec", help=f"a {spec}")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="overrides of the spec's base config")
    p.add_argument("--out", default=None, help=out)
    p.add_argument("--force", action="store_true", help="replace the results of another run in a non-empty --out")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hicjax", description=__doc__)
    parser.add_argument("--version", action=_Version, help="print the versions of hicjax, JAX, MuJoCo, MJX and the "
                                                          "JAX devices, and exit")
    parser.add_argument("--distributed", action="store_true",
                        help="join a multi-process JAX run (jax.distributed.initialize; on Slurm or Open MPI "
                             "the cluster is detected, else give the three options below); batches are "
                             "sharded over the devices of all processes, process 0 writes the results")
    parser.add_argument("--coordinator", default=None, help="host:port of process 0 (with --distributed)")
    parser.add_argument("--num-processes", type=int, default=None, help="(with --distributed)")
    parser.add_argument("--process-id", type=int, default=None, help="(with --distributed)")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scene", help="print a summary of the simulated scene")
    p.add_argument("--scene", default=None, help="an MJCF file instead of the packaged scene")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd_scene)
    p = sub.add_parser("run", help="run a batch of randomized closed-loop rollouts and write a run directory")
    p.add_argument("items", nargs="*", metavar="[CONFIG] [KEY=VALUE ...]",
                   help="a YAML config (default: the embedded default), then overrides of its keys, e.g. "
                        "controller.K2g=80 modes.switching=hard 'controller.K1g=[1500,1500,1500,100,100,100]'")
    p.add_argument("--rollouts", type=positive_int, default=None, help="number of rollouts (overrides run.rollouts)")
    p.add_argument("--seed", type=int, default=None, help="random seed, 0 to 2^32 − 1 (overrides run.seed)")
    p.add_argument("--out", default=None, help="run directory (default: runs/NAME-TIMESTAMP); must be new or empty")
    p.add_argument("--force", action="store_true", help="write into a non-empty --out, replacing its run files")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout (and nothing else)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("sweep", help="run a parameter sweep from a YAML spec (resumes an interrupted one)")
    _spec_arguments(p, "sweep spec, e.g. sweeps/quick.yaml", "sweep directory (default: runs/sweep-NAME; rerun to "
                    "resume)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout (logs go to stderr)")
    p.add_argument("--chunk", type=positive_int, default=None, help="rollouts per compiled call and per file written")
    p.add_argument("--rollouts", type=positive_int, default=None, help="rollouts per point instead of the spec's")
    p.add_argument("--strategy", choices=("auto", "vmap", "loop"), default=None,
                   help="batch execution (default: the base config's run.strategy)")
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("tune", help="tune traced parameters by gradients (optax); resumes from its checkpoint")
    _spec_arguments(p, "tuning spec, e.g. sweeps/tune.yaml", "tuning directory (default: runs/tune-NAME; rerun to "
                    "resume)")
    p.add_argument("--no-eval", action="store_true", help="skip the held-out evaluation")
    p.add_argument("--no-search", action="store_true", help="skip the random, grid and CMA-ES baselines")
    p.add_argument("--replicate", type=nonnegative_int, default=0, metavar="K", help="replicate K of the contest: "
                   "other training and validation streams, the same held-out scenarios (runs/tune-NAME-rK)")
    p.set_defaults(func=_cmd_tune)
    _tuning_commands(sub)
    cli_results.add_commands(sub)
    return parser


def _tuning_commands(sub) -> None:
    """The subcommands that judge tuning: contest, gradcheck."""
    p = sub.add_parser("contest", help="gradient tuning against black-box search over seeds at fair budgets, from "
                                       "gated starts (tuning specs with a contest section); resumes")
    p.add_argument("specs", nargs="+", metavar="SPEC", help="tuning specs with a contest section, e.g. "
                   "sweeps/tune_mistuned.yaml sweeps/tune_stiff_neck.yaml")
    p.add_argument("--overrides", nargs="*", default=[], metavar="KEY=VALUE", help="overrides of every spec's base "
                   "config")
    p.add_argument("--out", default=None, help="contest directory (default: runs/contest; one folder per problem)")
    p.add_argument("--force", action="store_true", help="replace another contest's results in a problem's folder")
    p.add_argument("--gate-only", action="store_true", help="run the gates alone (the null control)")
    p.add_argument("--gate", nargs=2, type=positive_int, default=None, metavar=("DRAWS", "SCENARIOS"),
                   help="the gate's size in place of each spec's (contest.gate: 64 draws on 256 scenarios), e.g. "
                        "a gate sized for a CPU")
    p.add_argument("--strategy", choices=("auto", "vmap", "loop"), default=None,
                   help="batch execution (default: the base config's run.strategy)")
    p.set_defaults(func=_cmd_contest)
    p = sub.add_parser("gradcheck", help="pathwise gradient of a tuning spec against finite differences, per batch size")
    p.add_argument("spec", help="a tuning spec, e.g. sweeps/tune.yaml")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="overrides of the spec's base config")
    p.add_argument("--batches", default="16,64", help="comma-separated batch sizes (default 16,64)")
    p.add_argument("--repeats", type=positive_int, default=3, help="independent batches per size (default 3)")
    p.add_argument("--h", type=positive_float, default=0.05, help="central-difference step in z (default 0.05)")
    p.add_argument("--params", default=None, help="comma-separated parameters to difference (default: all)")
    p.add_argument("--per-call", type=positive_int, default=None, help="on a GPU, rollouts per compiled call "
                   "of the finite differences (default 4096; more cost little more while the cycle's latency rules)")
    p.add_argument("--diagnose", action="store_true",
                   help="per interaction type and objective term, pathwise against FD at h and h/4, and the tangent's "
                        "growth over the horizon (hicjax/tuning/diagnose.py), on the first batch size")
    p.add_argument("--interactions", default=None, help="--diagnose: comma-separated interaction types (default all)")
    p.add_argument("--out", default=None, help="output directory (default runs/gradcheck-NAME)")
    p.set_defaults(func=_cmd_gradcheck)


def _cmd_gradcheck(args: argparse.Namespace) -> int:
    from hicjax.core import config
    from hicjax.tuning import gradcheck, tunespec
    from hicjax.cycle.batch import resolve_strategy

    tu = tunespec.load(args.spec, overrides=config.parse_overrides(args.overrides))
    try:
        batches = [int(x) for x in args.batches.split(",")]
    except ValueError:
        raise config.ConfigError(f"--batches: expected comma-separated integers, got {args.batches!r}") from None
    if min(batches) < 1:
        raise config.ConfigError(f"--batches: every batch size must be >= 1, got {args.batches!r}")
    per_call = tunespec.GROUP_ROLLOUTS if args.per_call is None else args.per_call
    strategy = resolve_strategy(tu.base_cfg.run.strategy)
    keys = args.params.split(",") if args.params else None
    unknown = set(keys or []) - {p.key for p in tu.params}
    if unknown:
        raise config.ConfigError(f"--params: {sorted(unknown)} are not parameters of {args.spec} ({[p.key for p in tu.params]})")
    if args.diagnose:
        from hicjax.tuning import diagnose

        out = _out(args, "gradcheck", "diagnose-" + os.path.splitext(os.path.basename(args.spec))[0])
        diagnose.run(tu, out, batches[0], args.h, strategy, keys=keys, interactions=(args.interactions or None)
                     and args.interactions.split(","))
        print(f"diagnosis directory: {out} (diagnosis.csv, diagnosis.md, diagnosis.png)")
        return 0
    if not 2 <= args.repeats <= 1000:
        raise config.ConfigError("gradcheck needs 2 <= --repeats <= 1000 (the spread between independent batches; its "
                                 "seeds are the spec's seed + 100 + r)")
    out = _out(args, "gradcheck", os.path.splitext(os.path.basename(args.spec))[0])
    gradcheck.run(tu, out, batches, args.repeats, args.h, strategy, keys=keys, per_call=per_call)
    print(f"gradcheck directory: {out} (gradcheck.csv, gradcheck.md)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
