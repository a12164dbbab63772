"""The mock fleet node: plays every UAV and UGV of the planner's plan in simulated time (docs/ROS.md).

The vehicles are `coroute_ros.mission.simulated_fleet.Fleet`; this node feeds it wall time x `speedup`,
publishes /clock, odometry, battery and events, and waits for the planner at recharge events
(the planner may ask it to hold the clock at a horizon until the new plan is in).
"""
from __future__ import annotations

import json
import math
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from ..storage.atomic_file import write_text_atomic
from ..mission.disturbance import World, parse_disturbance
from ..mission.link import EventOutbox
from ..mission.simulated_fleet import FLYING, RECHARGING, Event, Fleet, fleet_from_dict, fleet_to_dict
from ..problem.errors import InputError
from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.simulator import simulate
from . import interfaces
from .interfaces import BOOL, DOUBLE, INTEGER, STRING


PARAMS = {
    "speedup": (240.0, ("simulated seconds per wall second (240: a 4-hour mission in a minute)", DOUBLE, False, 0.01,
                        1e6)),
    "rate_hz": (10.0, ("publication rate of clock, odometry, battery and fleet state (wall Hz)", DOUBLE, False, 0.5,
                       200.0)),
    "ack_timeout": (5.0, ("wall seconds to wait for the planner's answer to a recharge event (the event is sent "
                          "again until the planner acknowledges it)", DOUBLE, False, 0.0, 600.0)),
    "hold_timeout": (60.0, ("wall seconds to hold the clock for a new plan the planner announced", DOUBLE, False, 0.0,
                            3600.0)),
    "wait_for_plan": (120.0, ("wall seconds to wait for the first plan before giving up", DOUBLE, False, 1.0, 86400.0)),
    "out_dir": ("", ("write executed_instance.json and executed_plan.json here at the end; empty: don't", STRING)),
    "exit_on_complete": (False, ("exit once the mission is complete", BOOL)),
    "frame_id": ("map", ("frame of odometry", STRING, True)),
    "uav_altitude": (50.0, ("z of flying UAVs in odometry", DOUBLE, False, 0.0, 10000.0)),
    "silent": ("", ("comma-separated agents that stop publishing (to test lost-agent handling)", STRING)),
    "dead": ("", ("comma-separated agents that fail for good: stop moving (after a recharge under way) and "
                  "publishing", STRING)),
    "state_file": ("", ("persist the fleet's record here atomically and resume from it at start; empty: off", STRING,
                        True)),
    # a world that is not the model (mission/disturbance.py): none flies the model exactly
    "disturbance": ("none", ("the world the fleet plays: a preset (none, calm, windy, gusty), optionally with "
                             "NAME=VALUE overrides after it, or NAME=VALUE pairs alone", STRING, True)),
    "disturbance_seed": (0, ("seed of the disturbed world (the same seed plays the same world)", INTEGER, True, 0,
                             2**31 - 1)),
}


class MockFleetNode(Node):
    def __init__(self, parameter_overrides=None):
        super().__init__("coroute_mock_fleet", parameter_overrides=parameter_overrides or [])
        for name, (default, args) in PARAMS.items():
            self.declare_parameter(name, default, interfaces.parameter_descriptor(*args))
        self.world = World(parse_disturbance(self.get_parameter("disturbance").value),
                           self.get_parameter("disturbance_seed").value)  # InputError: main says which field
        self.fleet: Fleet | None = None
        self.outbox = EventOutbox()  # events kept until the planner acknowledges them (docs/ROS.md, The link)
        self.held = {}  # silent agent -> its events, sent once it reports again
        self.sync = {}  # the planner's latest latched sync
        self.waiting_ack = None  # (seq, wall deadline)
        self.hold = None  # {"t": horizon, "revision": r, "deadline": wall}
        self.complete = False
        self.started_wall = time.monotonic()
        self.last_wall = None
        self.pending_plan = None
        self._verdict = None
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import BatteryState
        self._Odometry, self._BatteryState = Odometry, BatteryState
        self.pub_clock = self.create_publisher(Clock, interfaces.CLOCK, interfaces.STREAM)
        self.pub_events = self.create_publisher(String, interfaces.EVENTS, interfaces.RELIABLE)
        self.pub_state = self.create_publisher(String, interfaces.FLEET_STATE, interfaces.STREAM)
        self.pub_exec = self.create_publisher(String, interfaces.EXECUTED, interfaces.LATCHED)
        self._odom, self._batt = {}, {}
        self.create_subscription(String, interfaces.PLAN, self._on_plan, interfaces.LATCHED)
        self.create_subscription(String, interfaces.SYNC, self._on_sync, interfaces.LATCHED)
        self._timer = self.create_timer(1.0 / self.get_parameter("rate_hz").value, self._tick)
        self.state_file = self.get_parameter("state_file").value
        self._last_ack_event = None  # the event we wait an answer for (asked again after a restart)
        self._saved_wall = 0.0
        self._resume()

    # ---- persistence ----------------------------------------------------------------------------
    def _resume(self):
        if not self.state_file or not Path(self.state_file).exists():
            return
        try:
            d = json.loads(Path(self.state_file).read_text())
            self.fleet = fleet_from_dict(d["fleet"])
            self.outbox = EventOutbox.from_dict(d["outbox"])
            self.held = {k: list(v) for k, v in d.get("held", {}).items()}
        except (InputError, ValueError, KeyError, TypeError) as e:
            self.get_logger().error(f"cannot resume from {self.state_file}: {e}; waiting for a plan")
            self.fleet = None
            return
        self.get_logger().info(f"resumed revision {self.fleet.revision} at {self.fleet.t / 60:.1f} min from "
                               f"{self.state_file}")
        if d.get("hold") is not None:
            self.hold = {**d["hold"], "deadline": time.monotonic() + self.get_parameter("hold_timeout").value}
        ev = d.get("waiting_event")
        if ev is not None:  # still waiting: the event is in the outbox, sent again until answered
            self._last_ack_type = ev["type"]
            self._last_ack_event = ev
            self.waiting_ack = (ev["seq"], time.monotonic() + self._answer_timeout(ev["type"]))
        if d.get("complete"):
            self._finish(d.get("verdict"))

    def _hold_shown(self):
        """The hold kept, as the state file and /coroute/fleet/state show it (its wall deadline is ours)."""
        return None if self.hold is None else {"t": self.hold["t"], "revision": self.hold["revision"]}

    def _save(self, force=False):
        if not self.state_file or self.fleet is None:
            return
        now = time.monotonic()
        if not force and now - self._saved_wall < 0.5:
            return
        self._saved_wall = now
        try:
            data = json.dumps({"fleet": fleet_to_dict(self.fleet), "outbox": self.outbox.to_dict(), "held": self.held,
                               "hold": self._hold_shown(), "verdict": self._verdict,
                               "waiting_event": self._last_ack_event if self.waiting_ack else None,
                               "complete": self.complete})
            write_text_atomic(self.state_file, data)
        except OSError as e:
            self.get_logger().error(f"cannot save the fleet to {self.state_file}: {e}")

    # ---- inputs -------------------------------------------------------------------------------
    def _on_plan(self, msg):
        try:
            d = json.loads(msg.data)
            inst = Instance.from_dict(d["instance"])
            plan = Plan.from_dict(d["plan"])
            rev = int(d["revision"])
        except (InputError, ValueError, KeyError, TypeError) as e:
            self.get_logger().error(f"unreadable plan message: {e}")
            return
        if self.fleet is not None and rev <= self.fleet.revision:
            return
        if self.fleet is None:
            self.fleet = Fleet(inst, plan, float(d["effective_s"]), d.get("committed", {}), world=self.world)
            self.fleet.revision = rev
            self.get_logger().info(f"revision {rev}: starting the mission with {len(inst.team.uavs)} UAV(s), "
                                   f"{len(inst.team.ugvs)} UGV(s), {len(inst.tasks)} tasks")
        else:
            if self.fleet.t > float(d["effective_s"]) + 1e-6:
                self.get_logger().error(f"revision {rev} takes effect at {d['effective_s']:.1f} s but the fleet is "
                                        f"already at {self.fleet.t:.1f} s")
            problems = self.fleet.load(inst, plan, float(d["effective_s"]), d.get("committed", {}), rev)
            for p in problems:
                self.get_logger().error(f"BROKEN RULE {p['agent']}: {p['rule']}: {p['message']}")
            if problems:  # the violations go to the planner as events: it replans from the revision flown
                self.get_logger().error(f"revision {rev} refused at {self.fleet.t / 60:.1f} min; flying revision "
                                        f"{self.fleet.revision} on")
            else:
                self.get_logger().info(f"revision {rev} loaded at {self.fleet.t / 60:.1f} min")
        if self.hold is not None and rev >= self.hold["revision"]:
            self.hold = None
        self._save(force=True)
        self._apply_sync()

    def _on_sync(self, msg):
        try:
            d = json.loads(msg.data)
        except ValueError:
            return
        if not isinstance(d, dict):
            return
        self.sync = d
        self.outbox.ack(d.get("run"), d.get("acked"))
        self._apply_sync()

    def _apply_sync(self):
        """Follow the planner's latched word (docs/ROS.md, The link); called on every sync and plan."""
        d, f = self.sync, self.fleet
        if not d or f is None:
            return
        answer = d.get("answer") or {}
        if self.waiting_ack is not None and answer.get("event") == self.waiting_ack[0]:
            self.waiting_ack = None
        hold = d.get("hold")
        if isinstance(hold, dict) and int(hold.get("revision") or 0) > f.revision:
            h, rev = float(hold["t"]), int(hold["revision"])
            if self.hold is None or (self.hold["t"], self.hold["revision"]) != (h, rev):
                if h >= f.t - 1e-6:
                    self.hold = {"t": h, "revision": rev,
                                 "deadline": time.monotonic() + self.get_parameter("hold_timeout").value}
                    self.get_logger().info(f"holding at {h / 60:.1f} min for revision {rev} ({hold.get('reason')})")
                elif self._past_hold != (h, rev):
                    self._past_hold = (h, rev)
                    self.get_logger().warning(f"cannot hold at {h / 60:.1f} min for revision {rev}: already at "
                                              f"{f.t / 60:.1f} min")
        elif self.hold is not None and int(d.get("revision") or 0) <= f.revision:
            self.get_logger().info(f"released: revision {self.hold['revision']} will not come")
            self.hold = None  # the replan we held for was refused or dropped: carry on
        verdict = d.get("verdict")
        if isinstance(verdict,
                      dict) and f.stalled() and not self.complete and int(d.get("revision") or 0) <= f.revision:
            self._finish(verdict)

    _past_hold = None

    # ---- time -----------------------------------------------------------------------------------
    def _tick(self):
        now = time.monotonic()
        dt = 0.0 if self.last_wall is None else min(now - self.last_wall, 0.5)
        self.last_wall = now
        if self.fleet is None:
            if now - self.started_wall > self.get_parameter("wait_for_plan").value:
                self.get_logger().error("no plan arrived; giving up")
                raise SystemExit(3)
            return
        self._resend(now)
        if self.complete:
            self._publish_streams()
            return
        if self.waiting_ack is not None:
            if now < self.waiting_ack[1]:
                self._publish_streams()
                return
            self.get_logger().warning(f"no answer from the planner to event {self.waiting_ack[0]}; carrying on "
                                      "(the event is sent again until the planner acknowledges it)")
            self.waiting_ack = None
            if self._last_ack_type == "routes_done":
                self._finish(None)
                return
        target = self.fleet.t + dt * self.get_parameter("speedup").value
        before = False
        out = []
        if self.hold is not None:
            if now > self.hold["deadline"]:
                self.get_logger().error(f"BROKEN PROMISE: revision {self.hold['revision']} did not arrive in "
                                        f"{self.get_parameter('hold_timeout').value:.0f} s; carrying on with the old "
                                        "plan")
                # said to the planner too: it replans from this revision if the one it announced comes too late
                out.append(self.outbox.add(_finite(Event(self.fleet.t, "hold_broken", "fleet",
                                                         {"hold": self._hold_shown(),
                                                          "revision": self.fleet.revision}).to_dict())))
                self.hold = None
            elif target >= self.hold["t"]:
                target, before = self.hold["t"], True
        dead = self._names("dead")
        for name in dead:
            if name in self.fleet.agents and not self.fleet.agents[name].dead:
                self.fleet.kill(name)
                self.get_logger().warning(f"{name} fails (parameter dead): it stops for good")
        events = self.fleet.advance(target, before)
        silent = self._silent()
        for ev in events:
            if ev.agent in dead:
                continue  # a failed agent reports nothing
            d = _finite(ev.to_dict())
            if ev.agent in silent:  # kept, and reported once the agent is heard again
                self.held.setdefault(ev.agent, []).append({**d, "late": True})
                continue
            d = self.outbox.add(d)
            out.append(d)
            if ev.needs_ack:
                self._last_ack_type = ev.type
                self._last_ack_event = d
                self.waiting_ack = (d["seq"], now + self._answer_timeout(ev.type))
        for name in [n for n in self.held if n not in silent]:
            self.get_logger().info(f"{name} reports again: {len(self.held[name])} event(s) it kept")
            out.extend(self.outbox.add(d) for d in self.held.pop(name))
        self._save(force=bool(out) or bool(events))  # saved before sent: nothing the planner hears is forgotten
        for d in out:
            self._send_event(d)
        if out:
            self.outbox.sent_now(now)
        self._publish_streams()

    _last_ack_type = None

    def _answer_timeout(self, event_type) -> float:
        """Wall seconds to wait for the answer: a recharge goes on after `ack_timeout`; at the end of every
        route the fleet waits up to `hold_timeout` for the planner's verdict (nothing moves meanwhile)."""
        return self.get_parameter("hold_timeout" if event_type == "routes_done" else "ack_timeout").value

    def _resend(self, now):
        for d in self.outbox.due(now):
            self.pub_events.publish(interfaces.string_msg(d))

    def _names(self, param) -> set:
        return {s.strip() for s in self.get_parameter(param).value.split(",") if s.strip()}

    def _silent(self) -> set:
        return self._names("silent") | self._names("dead")

    def _send_event(self, d):
        if d.get("type") == "violation":
            self.get_logger().error(f"BROKEN RULE {d.get('agent')}: {d.get('rule')}: {d.get('message')}")
        self.pub_events.publish(interfaces.string_msg(d))

    def _publish_streams(self):
        from rosgraph_msgs.msg import Clock
        f = self.fleet
        t = f.t
        self.pub_clock.publish(Clock(clock=interfaces.stamp(t)))
        silent = self._silent()
        frame = self.get_parameter("frame_id").value
        alt = self.get_parameter("uav_altitude").value
        cap = f.params.uav_battery_j
        report = f.state_report(hidden=silent)
        for name in report["agents"]:
            a = f.agents[name]
            x, y, yaw, vx, vy = f.pose(name)
            z = alt if (a.kind == "uav" and a.mode == FLYING) else 0.0
            if name not in self._odom:
                self._odom[name] = self.create_publisher(self._Odometry, interfaces.odom_topic(name), interfaces.SENSOR)
                if a.kind == "uav":
                    self._batt[name] = self.create_publisher(self._BatteryState, interfaces.battery_topic(name),
                                                             interfaces.SENSOR)
            od = self._Odometry()
            od.header.stamp = interfaces.stamp(t)
            od.header.frame_id = frame
            od.child_frame_id = f"{name}/base_link"
            od.pose.pose.position.x, od.pose.pose.position.y, od.pose.pose.position.z = float(x), float(y), float(z)
            od.pose.pose.orientation.z, od.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
            od.twist.twist.linear.x = math.hypot(vx, vy)
            self._odom[name].publish(od)
            if a.kind == "uav":
                e = f.battery(name)
                b = self._BatteryState()
                b.header.stamp = interfaces.stamp(t)
                b.header.frame_id = f"{name}/base_link"
                b.percentage = float(max(0.0, min(1.0, e / cap)))
                b.power_supply_status = (b.POWER_SUPPLY_STATUS_CHARGING if a.mode == RECHARGING
                                         else b.POWER_SUPPLY_STATUS_DISCHARGING)
                b.present = True
                self._batt[name].publish(b)
        self.pub_state.publish(interfaces.string_msg({**report, "violations": len(f.violations),
                                                      "complete": self.complete,
                                             "hold": self._hold_shown(), "run": self.outbox.run,
                                             "unacked": len(self.outbox.unacked)}))

    # ---- the end ---------------------------------------------------------------------------------
    def _finish(self, verdict):
        """The mission is over: the planner's verdict (None: the planner did not answer at the end)."""
        if self.complete:
            return
        self.complete = True
        self._verdict = verdict
        f = self.fleet
        executed = f.executed_for_check()
        res = simulate(f.instance, executed)
        measured = executed.planner["measured_mission_time_s"]
        if executed.mission_time_s is None:
            self.get_logger().warning(executed.planner["note"])
        visited = f.visited()
        missing = [t.id for t in f.instance.tasks if t.id not in visited]
        report = {"instance": f.instance.to_dict(), "plan": executed.to_dict(),
                  "mission_time_s": measured, "check_mission_time_s": res.mission_time_s,
                  "check_feasible": res.feasible,
                  "check_violations": [str(v) for v in res.violations], "fleet_violations": f.violations,
                  "unvisited": missing, "revision": f.revision,
                  "mission_complete": bool(verdict and verdict.get("complete")), "verdict": verdict}
        out = self.get_parameter("out_dir").value
        if out:
            Path(out).mkdir(parents=True, exist_ok=True)
            f.instance.save(Path(out) / "executed_instance.json")
            executed.save(Path(out) / "executed_plan.json")
        self.pub_exec.publish(interfaces.string_msg(_finite(report)))
        done = bool(verdict and verdict.get("complete"))
        d = self.outbox.add(_finite(Event(f.t, "mission_complete" if done else "mission_failed", "fleet",
                                          {"mission_time_s": measured, "check_feasible": res.feasible,
                                           "verdict": verdict}).to_dict()))
        self._save(force=True)
        self._send_event(d)
        level = self.get_logger().info if res.feasible and not f.violations and done else self.get_logger().error
        level(f"mission {'complete' if done else 'ENDED INCOMPLETE'} at {measured / 60:.1f} min"
              + ("" if done else f" ({(verdict or {}).get('reason') or 'no verdict from the planner'})")
              + f"; executed mission {'passes' if res.feasible else 'FAILS'} the simulator"
              + ("" if res.feasible else f": {res.violations[0]}"))
        if self.get_parameter("exit_on_complete").value:
            self._exit_after = time.monotonic() + 5.0
            self.create_timer(0.2, self._exit)

    def _exit(self):
        """Exit once the planner has acknowledged every event (at most 5 s after the end)."""
        if not self.outbox.unacked or time.monotonic() > self._exit_after:
            raise SystemExit(0)


def _finite(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


USAGE = """usage: fleet [--ros-args -p NAME:=VALUE ... --params-file FILE -r FROM:=TO ...]

The coroute mock fleet (docs/ROS.md): plays the planner's plan with simulated vehicles. Parameters:
config/fleet.yaml (speedup, out_dir, state_file, dead, silent, ...). Stops cleanly on SIGINT or SIGTERM."""


def main(args=None):
    args = list(args if args is not None else sys.argv)
    if any(a in ("-h", "--help") for a in args[1:args.index("--ros-args") if "--ros-args" in args else None]):
        print(USAGE)
        return 0
    interfaces.ensure_local_discovery()
    # our own handlers, as the planner's: with rclpy's, a signal shuts the context down from another
    # thread, and an executor that is between two waits then fails to build its wait set (exit 1)
    stop = []
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    node = None
    code = 0
    try:
        node = MockFleetNode()
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        while not stop and rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as e:
        code = int(e.code or 0)
    except InputError as e:
        print(f"fleet: error: {e}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node._save(force=True)  # a clean stop leaves the latest record
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
