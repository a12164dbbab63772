"""`coroute status`: print the planner's mission status (once, or --follow)."""
from __future__ import annotations

import json
import time

from ..mission.status_line import status_line
from . import _ros


def register(sub):
    p = sub.add_parser("status", help="print the running mission's status (ROS 2)")
    p.add_argument("--follow", action="store_true", help="keep printing every status message")
    p.add_argument("--json", action="store_true", help="print the raw JSON")
    _ros.add_client_args(p, timeout_help="seconds to wait for a status")
    p.set_defaults(func=run)


def run(args) -> int:
    with _ros.ros_client(args) as node:
        if not node.wait_for(lambda: node.status is not None, args.timeout):
            print(f"coroute status: no status within {args.timeout:.0f} s", flush=True)
            return 2
        seen = 0
        while True:
            if node.status_count > seen:
                seen = node.status_count
                print(json.dumps(node.status) if args.json else status_line(node.status), flush=True)
            if not args.follow:
                node.exit_code = 0
                return 0
            node.spin_for(0.2)
            time.sleep(0)
