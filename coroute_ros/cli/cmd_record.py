"""`coroute record`: record a running mission to a rosbag2 bag in MCAP storage."""
from __future__ import annotations

from pathlib import Path

from ..problem.errors import InputError
from . import _ros


def register(sub):
    p = sub.add_parser("record", help="record a running mission to a rosbag2 bag, MCAP storage (ROS 2)",
                       description="Record /clock, every agent's path, odometry and battery, markers, status, "
                                   "plan, results and fleet events of a running mission, with their types and "
                                   "offered QoS, until SIGINT or SIGTERM (exit 0, the bag complete). The bag "
                                   "opens with `ros2 bag info/play`, Foxglove and rosbags.")
    p.add_argument("--out", required=True, help="bag folder to create (must not exist)")
    p.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")
    p.add_argument("--quiet", action="store_true", help="no start and end lines")
    _ros.add_domain_arg(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..bags.names import validate_namespace

    namespace = validate_namespace(args.namespace)
    if args.duration is not None and not args.duration > 0:
        raise InputError("--duration", f"must be > 0, got {args.duration}")
    out = Path(args.out)
    if out.exists():
        raise InputError("--out", f"{out} exists already (a bag is never overwritten)")
    _ros.setup_env(args)
    from ..ros.recorder import record
    return record(out, namespace, args.duration, args.quiet)
