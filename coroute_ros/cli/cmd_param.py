"""`coroute param get|set NODE NAME [VALUE]`: what `ros2 param get|set` does (ros2cli is not on PyPI)."""
from __future__ import annotations

from ..problem.errors import InputError
from . import _ros


def register(sub):
    p = sub.add_parser("param", help="get or set a parameter of a running node (ROS 2), as `ros2 param` does")
    ops = p.add_subparsers(dest="op", metavar="OP")
    ops.required = True
    for op, text in (("get", "print a parameter"), ("set", "set a parameter (VALUE in YAML: 256, 1.0, true, "
                                                            "[uav0, uav1], text)")):
        q = ops.add_parser(op, help=text)
        q.add_argument("node", help="node name, e.g. /coroute_planner or /team_a/coroute_planner")
        q.add_argument("name", help="parameter name, e.g. samples or team.uavs")
        if op == "set":
            q.add_argument("value")
        _ros.add_client_args(q, namespace=False, timeout_help="seconds to wait for the node")
        q.set_defaults(func=run)


def _value(text: str, current):
    """VALUE as YAML, made to fit the parameter's current type (an int for a double, ...)."""
    import yaml

    try:
        v = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise InputError("VALUE", f"not YAML: {e}") from None
    if isinstance(current, float) and isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    if isinstance(current, list) and v is None:
        return []
    if isinstance(current, str) and not isinstance(v, str):
        return text
    return v


def run(args) -> int:
    return _ros.answer(args, lambda node: _answer(args, node), name="coroute_param", waits=3)


def _answer(args, node) -> tuple[int, str]:
    import rclpy
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    pc = AsyncParameterClient(node, args.node)
    if not pc.wait_for_services(args.timeout):
        return 2, f"coroute param: no node {args.node} answered within {args.timeout:.0f} s"
    fut = pc.get_parameters([args.name])
    rclpy.spin_until_future_complete(node, fut, timeout_sec=args.timeout)
    values = fut.result().values if fut.result() is not None else []
    known = bool(values) and values[0].type != ParameterType.PARAMETER_NOT_SET
    current = Parameter.from_parameter_msg(ParameterMsg(name=args.name, value=values[0])) if known else None
    if args.op == "get":
        if not known:
            return 2, f"coroute param: {args.node} has no parameter {args.name!r}"
        return 0, f"{args.name}: {current.value}"
    value = _value(args.value, None if current is None else current.value)
    kind = current.type_ if current is not None and isinstance(value, list) else None  # [] has no type of its own
    fut = pc.set_parameters([Parameter(args.name, kind, value) if kind else Parameter(args.name, value=value)])
    rclpy.spin_until_future_complete(node, fut, timeout_sec=args.timeout)
    if fut.result() is None:
        return 2, f"coroute param: {args.node} did not answer"
    res = fut.result().results[0]
    if not res.successful:
        return 2, f"refused: {args.name}: {res.reason}"
    return 0, f"set {args.name}"
