"""`coroute fleet`: run the mock fleet node (same as the `fleet` console script)."""
from __future__ import annotations

from . import _ros


def register(sub):
    p = sub.add_parser("fleet", help="run the mock fleet node (ROS 2): plays the plan in simulated time",
                       description="Run the mock fleet node. Any --ros-args ... at the end go to rclpy as they are.")
    p.add_argument("--params-file", help="ROS parameters file, e.g. config/fleet.yaml")
    p.add_argument("--speedup", type=float, help="simulated seconds per wall second (default 240)")
    p.add_argument("--out", help="write the executed mission here at the end")
    p.add_argument("--exit-on-complete", action="store_true")
    p.add_argument("--state-file", help="persist the fleet's record here and resume from it")
    p.add_argument("--dead", help="comma-separated agents that fail for good (also settable live)")
    p.add_argument("--silent", help="comma-separated agents that stop reporting (also settable live)")
    p.add_argument("--ack-timeout", type=float, help="wall seconds to wait for the planner's answer to a recharge")
    p.add_argument("--hold-timeout", type=float, help="wall seconds to hold for a revision the planner announced")
    p.add_argument("--disturbance", help="the world the fleet plays: none (default), calm, windy, gusty, optionally "
                                         "with NAME=VALUE overrides (windy,battery_health=0.9)")
    p.add_argument("--disturbance-seed", type=int, help="seed of the disturbed world")
    _ros.add_domain_arg(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..mission.disturbance import parse_disturbance
    from ..problem.errors import InputError
    if args.disturbance is not None:
        parse_disturbance(args.disturbance, "--disturbance")  # refused here with the field, before any ROS
    if args.disturbance_seed is not None and not 0 <= args.disturbance_seed < 2**31:
        raise InputError("--disturbance-seed", f"must be 0..{2**31 - 1}, got {args.disturbance_seed}")
    _ros.setup_env(args)
    from ..ros.mock_fleet_node import main
    params = {"speedup": None if args.speedup is None else float(args.speedup), "out_dir": args.out,
              "exit_on_complete": True if args.exit_on_complete else None, "state_file": args.state_file,
              "dead": args.dead, "silent": args.silent, "ack_timeout": args.ack_timeout,
              "hold_timeout": args.hold_timeout, "disturbance": args.disturbance,
              "disturbance_seed": args.disturbance_seed}
    return main(["fleet"] + _ros.ros_args(params, args.params_file, args.ros_args))
