"""`coroute tasks add|remove`: send task changes to a running planner and print its verdict."""
from __future__ import annotations

import json

from ..problem.errors import InputError
from . import _ros


def register(sub):
    p = sub.add_parser("tasks", help="add or remove task points of a running mission (ROS 2)")
    ops = p.add_subparsers(dest="op", metavar="OP")
    ops.required = True
    a = ops.add_parser("add", help="add tasks: --aerial ID X Y, --ground ID ROAD_NODE, or --json MESSAGE")
    a.add_argument("--aerial", nargs=3, action="append", default=[], metavar=("ID", "X", "Y"),
                   help="an aerial task at X, Y metres (repeatable)")
    a.add_argument("--ground", nargs=2, action="append", default=[], metavar=("ID", "NODE"),
                   help="a ground task at road node NODE (repeatable)")
    a.add_argument("--json", help="a raw task message (docs/ROS.md)")
    r = ops.add_parser("remove", help="remove tasks not yet visited")
    r.add_argument("ids", nargs="+")
    for q in (a, r):
        _ros.add_client_args(q)
        q.set_defaults(func=run)


def build(args) -> str:
    if args.op == "remove":
        return json.dumps({"op": "remove", "ids": args.ids})
    if args.json:
        return args.json
    tasks = []
    for tid, x, y in args.aerial:
        try:
            tasks.append({"id": tid, "kind": "aerial", "x": float(x), "y": float(y)})
        except ValueError:
            raise InputError("--aerial", f"X and Y must be numbers, got {x!r} {y!r}") from None
    for tid, node in args.ground:
        try:
            tasks.append({"id": tid, "kind": "ground", "road_node": int(node)})
        except ValueError:
            raise InputError("--ground", f"NODE must be an integer, got {node!r}") from None
    if not tasks:
        raise InputError("tasks add", "give --aerial, --ground or --json")
    return json.dumps({"op": "add", "tasks": tasks})


def run(args) -> int:
    return send(args, "tasks", build(args))


def send(args, topic: str, text: str) -> int:
    return _ros.answer(args, lambda node: _answer(args, node, topic, text), waits=2)


def _answer(args, node, topic: str, text: str) -> tuple[int, str]:
    if not node.wait_planner(args.timeout):
        return 2, (f"coroute {topic}: no planner answered within {args.timeout:.0f} s "
                   f"(ROS_DOMAIN_ID={__import__('os').environ.get('ROS_DOMAIN_ID', '0')})")
    out = node.send(topic, text, args.timeout)
    if out["accepted"] is None:
        return 2, f"coroute {topic}: sent, but no result came from the planner within {args.timeout:.0f} s"
    d = out["detail"]
    if out["accepted"]:
        return 0, (f"{d['status']} (request {d['request_id']}): {d['queued']} queued, {d['unchanged']} unchanged; "
                   "folded in at the next recharge event")
    return 2, f"refused (request {d['request_id']}): {d['field']}: {d['reason']}"
