"""The ``hicjax`` subcommands that look at results: render, view, report (and bench's entry; hicjax.cli has the
rest)."""

from __future__ import annotations

import argparse
import os

from hicjax.core.helpers import check_output_path, nonnegative_int, positive_float, positive_int


def _cmd_render(args: argparse.Namespace) -> int:
    from hicjax import render
    from hicjax.core.helpers import Progress

    out = args.out or os.path.join(args.run_dir, f"rollout{args.rollout}.gif")
    check_output_path(out, "--out", file=True)
    n = render.render(args.run_dir, args.rollout, out, fps=args.fps, width=args.width, height=args.height,
                      progress=Progress("hicjax render", unit="frames", waiting="loading the run"))
    print(f"{n} frames ({n / args.fps:.1f} s at {args.fps:g} fps) written to {out}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from hicjax import view

    n = view.view(args.run_dir, args.rollout, speed=args.speed)
    print(f"{n} recorded windows shown")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from hicjax import regenerate, report

    if args.update is not None or args.check is not None:
        files = args.update if args.update is not None else args.check
        for f in files:
            if not os.path.isfile(f):
                raise FileNotFoundError(f"{f!r} does not exist: give the Markdown files whose generated regions to "
                                        f"rewrite, e.g. README.md docs/results.md")
        changed = regenerate.update(files, check=args.check is not None)
        verb = "differ from their files" if args.check is not None else "rewritten"
        print("\n".join(f"{c}: {verb}" for c in changed) or "every generated region is up to date")
        return 1 if changed and args.check is not None else 0
    if not args.dirs:
        raise SystemExit("hicjax report: give run, sweep or tuning directories (or bench files), or --update / --check")
    check_output_path(args.out, "--out")
    print(report.report(args.dirs, args.out))
    print(f"written: {os.path.join(args.out, 'report.md')} and its figures")
    return 0


def add_commands(sub) -> None:
    """The subcommands that look at results: render, view, report, bench."""
    p = sub.add_parser("render", help="a GIF of one rollout of a run directory (mode and force overlaid)")
    p.add_argument("run_dir", help="a run directory written by hicjax run")
    p.add_argument("--rollout", type=nonnegative_int, default=0, help="which rollout (default 0)")
    p.add_argument("--out", default=None, help="the GIF (default: RUN_DIR/rolloutI.gif)")
    p.add_argument("--fps", type=positive_float, default=20.0, help="frames per second of simulated time")
    p.add_argument("--width", type=positive_int, default=320)
    p.add_argument("--height", type=positive_int, default=240)
    p.set_defaults(func=_cmd_render)
    p = sub.add_parser("view", help="replay a recorded rollout in MuJoCo's interactive viewer (needs a display)")
    p.add_argument("run_dir", help="a run directory written by hicjax run")
    p.add_argument("--rollout", type=nonnegative_int, default=0, help="which rollout (default 0)")
    p.add_argument("--speed", type=positive_float, default=1.0, help="playback speed, × real time (default 1)")
    p.set_defaults(func=_cmd_view)
    p = sub.add_parser("report", help="the README's tables and figures from study, tune, run and bench results")
    p.add_argument("dirs", nargs="*", help="sweep (variants), tuning or run directories, or bench JSON files")
    p.add_argument("--out", default="docs", help="where report.md and the figures go (default: docs)")
    p.add_argument("--update", nargs="+", metavar="MARKDOWN",
                   help="rewrite the generated regions of these files from the raw tables they name")
    p.add_argument("--check", nargs="+", metavar="MARKDOWN",
                   help="exit 1 if a generated region of these files differs from what its raw tables give")
    p.set_defaults(func=_cmd_report)
    sub.add_parser("bench", help="throughput and memory per batch size (hicjax bench --help)")
