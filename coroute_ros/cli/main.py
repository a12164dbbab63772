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

SUBCOMMANDS = ["quickstart", "generate", "check", "show", "plan", "bench", "train", "planner", "fleet", "demo",
               "tasks", "team", "status", "record"]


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


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
