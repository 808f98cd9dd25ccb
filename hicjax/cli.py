"""The ``hicjax`` command line."""

from __future__ import annotations

import argparse
import json
import sys


def _cmd_scene(args: argparse.Namespace) -> int:
    from hicjax.scene import load_scene, summary

    info = summary(load_scene(args.scene))
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"hicjax scene: {info['arm_dofs']} arm DOFs ({info['total_dofs']} in all, the neck's tissue spring included)")
    print("link masses [kg]: " + ", ".join(f"{k} {v:.3f}" for k, v in info["link_masses_kg"].items()))
    print(f"moving mass [kg]: arm {info['arm_moving_mass_kg']:.3f} + probe {info['probe_mass_kg']:.3f}")
    print("torque limits [N m]: " + ", ".join(f"{x:g}" for x in info["torque_limits_Nm"]))
    print("joint limits [rad]: " + ", ".join(f"[{a:g}, {b:g}]" for a, b in info["joint_limits_rad"]))
    print("contact pairs: " + ", ".join(info["contact_pairs"]))
    print(f"timestep: {info['timestep_s'] * 1e3:g} ms ({1 / info['timestep_s']:g} Hz); solver {info['solver']}")
    print("versions: " + ", ".join(f"{k} {v}" for k, v in info["versions"].items()))
    print("JAX devices: " + ", ".join(info["devices"]))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hicjax", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scene", help="print a summary of the simulated scene")
    p.add_argument("--scene", default=None, help="an MJCF file instead of the packaged scene")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd_scene)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"hicjax {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
