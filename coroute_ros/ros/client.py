"""A small rclpy client for the CLI, the demo and the tests: publish task/team messages, read status."""
from __future__ import annotations

import json
import time
import uuid

import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from . import interfaces


class Client(Node):
    def __init__(self, name: str = "coroute_client", follow=(interfaces.STATUS,), namespace: str = ""):
        super().__init__(name, namespace=namespace or "")
        self.results = []  # every result the planner published since we started
        self.create_subscription(String, interfaces.RESULTS, self._on_result, interfaces.RELIABLE)
        self.status = None
        self.status_count = 0
        self.last = {}
        self.received = {}  # topic -> list of decoded messages
        self.pub_tasks = self.create_publisher(String, interfaces.TASKS, interfaces.RELIABLE)
        self.pub_team = self.create_publisher(String, interfaces.TEAM, interfaces.RELIABLE)
        for topic in follow:
            qos = interfaces.LATCHED_READER if topic in (interfaces.STATUS, interfaces.PLAN, interfaces.EXECUTED,
                                                         interfaces.SYNC) else (
                interfaces.STREAM if topic == interfaces.FLEET_STATE else interfaces.RELIABLE)
            self.create_subscription(String, topic, self._cb(topic), qos)

    def _cb(self, topic):
        def cb(msg):
            try:
                d = json.loads(msg.data)
            except ValueError:
                return
            self.last[topic] = d
            if topic != interfaces.FLEET_STATE:
                self.received.setdefault(topic, []).append(d)
            if topic == interfaces.STATUS:
                self.status = d
                self.status_count += 1
        return cb

    def spin_for(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(self, timeout_sec=max(0.0, min(0.05, end - time.monotonic())))

    def wait_for(self, pred, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                if pred():
                    return True
            except (KeyError, TypeError, IndexError):
                pass
            rclpy.spin_once(self, timeout_sec=0.05)
        try:
            return bool(pred())
        except (KeyError, TypeError, IndexError):
            return False

    def wait_planner(self, timeout: float) -> bool:
        """Until the planner subscribes to our topics and a status has arrived."""
        return self.wait_for(lambda: self.pub_tasks.get_subscription_count() > 0 and
                             self.pub_team.get_subscription_count() > 0 and self.status is not None, timeout)

    def _on_result(self, msg):
        try:
            d = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(d, dict):
            self.results.append(d)
            del self.results[:-1000]

    def result_for(self, request_id: str, status=None) -> dict | None:
        for r in reversed(self.results):
            if r.get("request_id") == request_id and (status is None or r.get("status") in status):
                return r
        return None

    def send(self, topic: str, text: str, timeout: float = 5.0) -> dict:
        """Publish and wait for the planner's result of this message (docs/ROS.md, Results):
        {"accepted": True (queued or unchanged) | False (refused) | None (no answer), "detail": the
        result, "status": the latest status}. A JSON object gets a request_id if it has none; a
        message that is not one is matched to the next refusal on its topic."""
        pub = self.pub_tasks if topic == "tasks" else self.pub_team
        try:
            d = json.loads(text)
        except (ValueError, RecursionError):
            d = None
        rid = None
        if isinstance(d, dict):
            rid = d.get("request_id") if isinstance(d.get("request_id"), str) else None
            if rid is None and "request_id" not in d:
                rid = f"client-{uuid.uuid4().hex[:12]}"
                text = json.dumps({**d, "request_id": rid})
        seen = len(self.results)
        msg = String()
        msg.data = text
        pub.publish(msg)

        def mine():
            if rid is not None:
                return self.result_for(rid, ("queued", "unchanged", "refused"))
            return next((r for r in self.results[seen:] if r.get("topic") == topic and r.get("status") == "refused"),
                        None)

        out = [None]
        self.wait_for(lambda: out.__setitem__(0, mine()) or out[0] is not None, timeout)
        r = out[0]
        if r is None:
            return {"accepted": None, "detail": None, "status": self.status}
        self.spin_for(0.05)  # the status that follows the result
        return {"accepted": r["status"] != "refused", "detail": r, "status": self.status}
