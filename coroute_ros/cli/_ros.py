"""Shared bits of the ROS subcommands: domain id, local discovery, a client node."""
from __future__ import annotations

import contextlib
import os


def add_client_args(p, namespace=True, timeout_help="seconds to wait for the planner"):
    """The arguments of a command that talks to a running mission: how long to wait, and where it is."""
    p.add_argument("--timeout", type=float, default=10.0, help=timeout_help)
    add_domain_arg(p, namespace)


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


STARTUP_GRACE_S = 15.0  # rclpy import, init and discovery, on top of a command's own --timeout waits
TEARDOWN_S = 5.0  # the node's shutdown, once the command has printed its answer
TEARDOWN_HARD_AFTER_S = 1.0  # rclpy holds the GIL while it destroys a node: then only the hard stop can act


@contextlib.contextmanager
def ros_client(args, name="coroute_cli", follow=None, waits=1):
    """A client node for one command. The command ends by its --timeout even if the middleware
    blocks: `waits` --timeout waits plus STARTUP_GRACE_S (none with --follow), then TEARDOWN_S for
    the shutdown, which exits with `node.exit_code` (what the command printed) if it blocks (with 1
    and the stack, TEARDOWN_HARD_AFTER_S later, if it blocks holding the GIL)."""
    from ._watchdog import Watchdog
    setup_env(args)
    watchdog = Watchdog(f"coroute {args.command}")
    if not getattr(args, "follow", False):
        watchdog.arm(waits * args.timeout + STARTUP_GRACE_S)
    import rclpy
    from ..ros import interfaces
    from ..ros.client import Client
    rclpy.init(args=[])
    node = None
    try:
        node = Client(name, follow=follow or (interfaces.STATUS,), namespace=namespace(args))
        node.exit_code = 2
        watchdog.doing = "waiting for an answer"
        yield node
    finally:
        code = getattr(node, "exit_code", 2)
        watchdog.doing = "shutting the node down"
        watchdog.arm(TEARDOWN_S, code=code, answered=True, hard_after=TEARDOWN_HARD_AFTER_S)
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        watchdog.disarm()


def answer(args, ask, name="coroute_cli", waits=1) -> int:
    """Run `ask(node) -> (exit code, line)` in a client node; the line is printed before the
    node shuts down, so a shutdown that blocks cannot lose it. Returns the exit code."""
    with ros_client(args, name=name, waits=waits) as node:
        node.exit_code, line = ask(node)
        print(line, flush=True)
    return node.exit_code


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
