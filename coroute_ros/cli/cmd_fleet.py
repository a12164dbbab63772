"""`coroute fleet`: run the mock fleet node (same as the `fleet` console script)."""
from __future__ import annotations

from . import _ros


def register(sub):
    p = sub.add_parser("fleet", help="run the mock fleet node (ROS 2): plays the plan in simulated time")
    p.add_argument("--params-file", help="ROS parameters file, e.g. config/fleet.yaml")
    p.add_argument("--speedup", type=float, help="simulated seconds per wall second (default 240)")
    p.add_argument("--out", help="write the executed mission here at the end")
    p.add_argument("--exit-on-complete", action="store_true")
    _ros.add_domain_arg(p)
    p.set_defaults(func=run)


def run(args) -> int:
    _ros.setup_env(args)
    from ..ros.mock_fleet_node import main
    params = {"speedup": None if args.speedup is None else float(args.speedup), "out_dir": args.out,
              "exit_on_complete": True if args.exit_on_complete else None}
    return main(["fleet"] + _ros.ros_args(params, args.params_file))
