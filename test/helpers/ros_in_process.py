"""A planner node spun in this process, with a client node, over DDS on localhost, for the ROS
tests that need to reach into the node: set-up and the teardown that must run even when a test fails."""
import os
import threading
from contextlib import contextmanager


@contextmanager
def planner_in_process(salt: int, params: dict, client_name: str, follow=None):
    """Yields (planner node, client node). `salt` picks this test's ROS_DOMAIN_ID (parallel tests
    must not hear each other); `params` are planner parameters; `follow`: topics the client keeps."""
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(1 + (os.getpid() * 7 + salt) % 100))
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from coroute_ros.ros.client import Client
    from coroute_ros.ros.planner_node import PlannerNode

    rclpy.init(args=[])
    node = client = ex = spin = None
    try:
        node = PlannerNode([Parameter(k, value=v) for k, v in params.items()])
        client = Client(client_name) if follow is None else Client(client_name, follow=follow)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        spin = threading.Thread(target=ex.spin, daemon=True)
        spin.start()
        yield node, client
    finally:
        if ex is not None:
            ex.shutdown(5.0)
        if spin is not None:
            spin.join(5.0)
        for n in (client, node):
            if n is not None:
                n.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
