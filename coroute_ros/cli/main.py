"""`coroute`: the project's command line (ros2cli is not on PyPI).

Each subcommand lives in its own module `coroute_ros.cli.cmd_<name>` exposing
`register(subparsers)`; modules that are absent are skipped. Bad input is one line on stderr and
exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from ..problem.errors import CorouteError

SUBCOMMANDS = ["quickstart", "map", "generate", "check", "show", "plan", "bench", "train", "planner", "fleet", "demo",
               "tasks", "team", "status", "param", "record"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="coroute", description="Cooperative UAV-UGV mission planning.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"coroute_ros.cli.cmd_{name}")
        except ModuleNotFoundError as e:
            if e.name == f"coroute_ros.cli.cmd_{name}":
                continue
            raise
        module.register(sub)
    return parser


ROS_COMMANDS = ("planner", "fleet")  # the node commands: what follows --ros-args goes to rclpy as it is


def main(argv=None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    ros = argv[argv.index("--ros-args"):] if "--ros-args" in argv else []
    args = parser.parse_args(argv[:len(argv) - len(ros)])
    if ros and args.command not in ROS_COMMANDS:
        print(f"coroute {args.command}: error: --ros-args: only {' and '.join(ROS_COMMANDS)} take ROS arguments",
              file=sys.stderr)
        return 2
    args.ros_args = ros
    try:
        code = args.func(args)
    except CorouteError as e:
        print(f"coroute {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"coroute {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":
    sys.exit(main())
