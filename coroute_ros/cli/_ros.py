"""Shared bits of the ROS subcommands: domain id, local discovery, a client session."""
from __future__ import annotations

import contextlib
import os


def add_domain_arg(p, namespace=True):
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID to use (default: the environment's, else 0)")
    if namespace:
        p.add_argument("--namespace", default="",
                       help="the mission's ROS namespace, e.g. /team_a (the nodes' -r __ns:=/team_a)")


def namespace(args) -> str:
    """The --namespace as a node namespace ('' for the root), or InputError naming it."""
    from ..bags.names import validate_namespace
    ns = validate_namespace((getattr(args, "namespace", "") or "").strip())
    return "" if ns == "/" else ns


def setup_env(args):
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if getattr(args, "domain_id", None) is not None:
        from ..problem.errors import InputError
        if not 0 <= args.domain_id <= 232:
            raise InputError("--domain-id", f"must be 0..232, got {args.domain_id}")
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)


@contextlib.contextmanager
def client_session(args, name="coroute_cli", follow=None):
    setup_env(args)
    import rclpy
    from ..ros import common as C
    from ..ros.client import Client
    rclpy.init(args=[])
    node = None
    try:
        node = Client(name, follow=follow or (C.STATUS,), namespace=namespace(args))
        yield node
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def ros_args(params: dict, params_file=None, extra=()) -> list:
    """rclpy arguments: the params file, then our options as -p, then the user's own --ros-args
    (which come last, so they win, as on a `ros2 run` command line)."""
    out = ["--ros-args"]
    if params_file:
        out += ["--params-file", str(params_file)]
    for k, v in params.items():
        if v is None:
            continue
        if isinstance(v, bool):
            v = "true" if v else "false"
        out += ["-p", f"{k}:={v}"]
    extra = list(extra)
    return out + (extra[1:] if extra[:1] == ["--ros-args"] else extra)
