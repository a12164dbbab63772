"""`coroute team set|add|remove`: change the team of a running mission."""
from __future__ import annotations

import json

from . import _ros
from .cmd_tasks import send


def _names(text):
    return [n for n in (text or "").split(",") if n]


def register(sub):
    p = sub.add_parser("team", help="set, add or remove UAVs and UGVs of a running mission (ROS 2)")
    ops = p.add_subparsers(dest="op", metavar="OP")
    ops.required = True
    for op, text in (("set", "the whole team"), ("add", "agents joining at the depot"),
                     ("remove", "agents leaving after their current sortie")):
        q = ops.add_parser(op, help=text)
        q.add_argument("--uavs", default="", help="comma-separated UAV names, e.g. uav0,uav1")
        q.add_argument("--ugvs", default="", help="comma-separated UGV names")
        _ros.add_client_args(q)
        q.set_defaults(func=run)


def run(args) -> int:
    text = json.dumps({"op": args.op, "uavs": _names(args.uavs), "ugvs": _names(args.ugvs)})
    return send(args, "team", text)
