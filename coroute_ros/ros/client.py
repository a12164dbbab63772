"""A small rclpy client for the CLI, the demo and the tests: publish task/team messages, read status."""
from __future__ import annotations

import json
import time

import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from . import common as C


class Client(Node):
    def __init__(self, name: str = "coroute_client", follow=(C.STATUS,)):
        super().__init__(name)
        self.status = None
        self.status_count = 0
        self.last = {}
        self.received = {}  # topic -> list of decoded messages
        self.pub_tasks = self.create_publisher(String, C.TASKS, C.RELIABLE)
        self.pub_team = self.create_publisher(String, C.TEAM, C.RELIABLE)
        for topic in follow:
            qos = C.LATCHED if topic in (C.STATUS, C.PLAN, C.EXECUTED, C.SYNC) else (
                C.STREAM if topic == C.FLEET_STATE else C.RELIABLE)
            self.create_subscription(String, topic, self._cb(topic), qos)

    def _cb(self, topic):
        def cb(msg):
            try:
                d = json.loads(msg.data)
            except ValueError:
                return
            self.last[topic] = d
            if topic != C.FLEET_STATE:
                self.received.setdefault(topic, []).append(d)
            if topic == C.STATUS:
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

    def send(self, topic: str, text: str, timeout: float = 5.0) -> dict:
        """Publish and wait for the planner's verdict: {"accepted": bool, "status": ..., "detail": ...}."""
        pub = self.pub_tasks if topic == "tasks" else self.pub_team
        before_ok = (self.status or {}).get("last_accepted")
        before_no = (self.status or {}).get("last_refusal")
        t_sent = time.time()
        msg = String()
        msg.data = text
        pub.publish(msg)

        def verdict():
            st = self.status or {}
            ok, no = st.get("last_accepted"), st.get("last_refusal")
            if ok and ok != before_ok and ok.get("time", 0) >= t_sent - 1.0:
                return {"accepted": True, "detail": ok, "status": st}
            if no and no != before_no and no.get("time", 0) >= t_sent - 1.0:
                return {"accepted": False, "detail": no, "status": st}
            return None

        out = [None]
        self.wait_for(lambda: out.__setitem__(0, verdict()) or out[0] is not None, timeout)
        return out[0] or {"accepted": None, "detail": None, "status": self.status}
