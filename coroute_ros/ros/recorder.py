"""The mission recorder node: subscribes to a mission's topics as they appear (raw CDR, QoS adapted
to what the publishers offer, as `ros2 bag record` does) and hands every message to a MissionBag.

The fixed topics are subscribed at start, so volatile ones (events, results) lose nothing sent after
that; per-agent topics (paths, odometry, battery) are found by polling the graph, and being latched
or periodic they lose nothing that matters either.
"""
from __future__ import annotations

import importlib
import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from ..bags.names import AGENT, TopicSelection, resolve
from ..bags.writer import BagError, MissionBag, OfferedQos
from . import interfaces


STRING = "std_msgs/msg/String"
RECORDED = {interfaces.CLOCK: "rosgraph_msgs/msg/Clock", interfaces.STATUS: STRING, interfaces.PLAN: STRING,
            interfaces.EVENTS: STRING,
            interfaces.RESULTS: STRING, interfaces.MARKERS: "visualization_msgs/msg/MarkerArray"}
LATCHED_TOPICS = {interfaces.STATUS, interfaces.PLAN, interfaces.MARKERS}
PER_AGENT = [interfaces.path_topic(AGENT), interfaces.odom_topic(AGENT), interfaces.battery_topic(AGENT)]
RECORD_DEPTH = 1000  # the recorder's queue: it must not drop what a burst brings
POLL_S = 0.2


def offered_qos(profile) -> OfferedQos:
    return OfferedQos(reliability=ReliabilityPolicy(profile.reliability).name.lower(),
                      durability=DurabilityPolicy(profile.durability).name.lower(),
                      history=HistoryPolicy(profile.history).name.lower(), depth=int(profile.depth),
                      deadline_ns=profile.deadline.nanoseconds, lifespan_ns=profile.lifespan.nanoseconds,
                      liveliness=LivelinessPolicy(profile.liveliness).name.lower(),
                      liveliness_lease_ns=profile.liveliness_lease_duration.nanoseconds,
                      avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def requested_qos(reliable: bool, latched: bool) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def message_class(msgtype: str):
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RecorderNode(Node):
    def __init__(self, bag: MissionBag, namespace: str = "/"):
        super().__init__("coroute_recorder", namespace=namespace)
        self.bag = bag
        self.selection = TopicSelection(namespace, RECORDED, PER_AGENT)
        self._subs = {}  # topic -> (subscription, msgtype, reliable, latched)
        self._skipped = set()
        latched = {resolve(self.selection.namespace, name) for name in LATCHED_TOPICS}
        for topic, msgtype in self.selection.fixed.items():
            self._subscribe(topic, msgtype, reliable=True, latched=topic in latched)
        self.create_timer(POLL_S, self._discover)

    def _subscribe(self, topic, msgtype, reliable, latched):
        old = self._subs.pop(topic, None)
        if old is not None:
            self.destroy_subscription(old[0])
        sub = self.create_subscription(message_class(msgtype), topic, self._writer_for(topic, msgtype),
                                       requested_qos(reliable, latched), raw=True)
        self._subs[topic] = (sub, msgtype, reliable, latched)
        self.get_logger().info(f"{'re-' if old else ''}subscribed to {topic} ({msgtype}, "
                               f"{'reliable' if reliable else 'best effort'}, {'latched' if latched else 'volatile'})")

    def _discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self._skipped or not self.selection.wants(topic):
                continue
            msgtype = types[0]
            if not self.bag.knows_type(msgtype):
                self._skipped.add(topic)
                self.get_logger().warning(f"{topic}: type {msgtype} unknown to the bag writer; not recorded")
                continue
            offers = [i.qos_profile for i in self.get_publishers_info_by_topic(topic)]
            if not offers:
                continue
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
            have = self._subs.get(topic)
            # a request stricter than an offer gets nothing from that publisher: ask again, adapted
            if have is None or have[1] != msgtype or (have[2] and not reliable) or (have[3] and not latched):
                self._subscribe(topic, msgtype, reliable, latched)

    def _writer_for(self, topic, msgtype):
        def write(data: bytes):
            t_ns = time.time_ns()
            if not self.bag.has_topic(topic):
                offers = [offered_qos(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
                _, _, reliable, latched = self._subs[topic]
                self.bag.add_topic(topic, msgtype, offers or [offered_qos(requested_qos(reliable, latched))])
            self.bag.write(topic, t_ns, data)
        return write


def record(out, namespace: str = "/", duration_s: float | None = None, quiet: bool = False) -> int:
    """Record until SIGINT or SIGTERM (or `duration_s`), then close the bag: exit 0 with a complete bag."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    bag = MissionBag(out)
    bag.set_info("coroute.namespace", namespace)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = RecorderNode(bag, namespace)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        if not quiet:
            print(f"coroute record: recording namespace {namespace} to {out} (Ctrl-C to stop)", file=sys.stderr,
                  flush=True)
        end = None if duration_s is None else time.monotonic() + duration_s
        while not stop and (end is None or time.monotonic() < end):
            ex.spin_once(timeout_sec=0.1)
    except BagError as e:
        print(f"coroute record: error: {e}", file=sys.stderr)
        return 1
    finally:
        bag.close()
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    if not quiet:
        total = sum(bag.counts.values())
        print(f"coroute record: {total} messages on {len(bag.counts)} topics in {out}", file=sys.stderr, flush=True)
    return 0
