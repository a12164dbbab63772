"""The planner node: keeps the mission, folds task and team changes in at recharge events, publishes
the plan per agent (docs/ROS.md).

Callbacks only parse, validate and queue (MissionModel); planning runs on a worker thread, so the
node keeps answering while a replan is under way.
"""
from __future__ import annotations

import json
import os
import queue
import re
import signal
import sys
import threading
import time
from pathlib import Path

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from ..storage.atomic_file import write_text_atomic
from ..mission.link import EventInbox, new_run_id, sync_message
from ..mission.messages import MessageError, request_id_of
from ..mission.model import MissionModel
from ..planners import registry
from ..problem.errors import InputError
from ..problem.generator import DISTRIBUTIONS, generate
from ..problem.instance import Instance
from ..planners.contract import fallback_plan
from ..planners.defaults import FALLBACK_METHOD, node_defaults
from ..problem.params import PARAM_HELP, VehicleParams
from ..simulation.rules import rules_of
from . import common as C

SCENARIO_RE = re.compile(r"^U(\d+)G(\d+)(?:-(uniform|gaussian|rayleigh))?(?:-s(\d+))?$")
DEFAULTS = node_defaults()  # planners/defaults.py and problem/params.py: the one place defaults live
LATENCIES_KEEP = 100
TEAM_PARAMS = {"team.uavs": "uavs", "team.ugvs": "ugvs"}
BOOKKEEPING_SHARE = 0.1  # of replan_time_budget kept for the whole-mission check and the state file


def parse_scenario(text: str, uavs: int, ugvs: int, params: VehicleParams, map_file: str = "") -> Instance:
    """The scenario UxGy[-dist][-sSEED]: on the paper's roads, or on the roads file `map_file`
    (docs/MAPS.md; then y ground points of the map's)."""
    m = SCENARIO_RE.match(text.strip())
    if not m:
        raise InputError("scenario", f"expected UxGy[-{'|'.join(DISTRIBUTIONS)}][-sSEED], got {text!r}")
    a, g, dist, seed = int(m[1]), int(m[2]), m[3] or "uniform", int(m[4] or 0)
    if map_file:
        from ..maps.roads_file import RoadMap
        from ..maps.scenario import generate_on_map
        return generate_on_map(RoadMap.load(map_file), a, g, uavs, ugvs, dist, seed, params=params)
    return generate(a, g, uavs, ugvs, dist, seed, params=params)


def _descr(text, kind, read_only=False, lo=None, hi=None, step=None):
    d = ParameterDescriptor(description=text, type=kind, read_only=read_only)
    if kind == ParameterType.PARAMETER_DOUBLE and lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if kind == ParameterType.PARAMETER_INTEGER and lo is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=int(step or 1))]
    return d


D, I, S, B = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_STRING,
              ParameterType.PARAMETER_BOOL)

# name -> (default, descriptor args); defaults mirror config/planner.yaml
PARAMS = {
    "method": (DEFAULTS["method"], ("planning method from the registry; falls back to greedy-construct if unavailable",
                                    S)),
    "samples": (DEFAULTS["samples"], ("samples for sampling decoders (drl)", I, False, 1, 100000)),
    "replan_time_budget": (DEFAULTS["replan_time_budget"], ("wall-clock seconds a whole replan may take (a deadline)",
                                                            D, False, 0.05, 600.0)),
    "model": ("", ("model file for the drl methods; empty: the shipped model", S)),
    "frame_id": ("map", ("frame of every pose and marker", S, True)),
    "instance_file": ("", ("coroute.instance/1 file to plan; empty: use scenario", S, True)),
    "scenario": ("U45G15-uniform-s0", ("generated scenario UxGy[-dist][-sSEED] when no instance_file", S, True)),
    "map_file": ("", ("roads file (coroute.roads/1, `coroute map import`) the scenario is generated on; empty: the "
                      "paper's roads", S, True)),
    "uavs": (2, ("UAVs of the initial team (scenario only)", I, True, 1, 64)),
    "ugvs": (1, ("UGVs of the initial team (scenario only)", I, True, 1, 64)),
    # vehicle parameters of a scenario (an instance file brings its own): docs/PROBLEM.md section 2
    **{k: (DEFAULTS[k], (f"{PARAM_HELP[k][1]} ({PARAM_HELP[k][0]}; scenario only)", D, True, lo, hi))
       for k, lo, hi in (("uav_speed", 0.1, 100.0), ("ugv_speed", 0.1, 100.0), ("uav_battery_j", 1.0, 1e9),
                         ("uav_power_w", 1.0, 1e6), ("recharge_s", 0.0, 1e6), ("recharge_min_s", 0.0, 1e6))},
    "recharge_model": (DEFAULTS["recharge_model"], (f"{PARAM_HELP['recharge_model'][1]} (scenario only)", S, True)),
    "uav_altitude": (50.0, ("z of UAV poses between take-off and landing (display only)", D, False, 0.0, 10000.0)),
    "status_period": (1.0, ("seconds between periodic status messages", D, True, 0.05, 60.0)),
    "state_file": ("", ("persist the mission here on every change and resume from it at start; empty: off", S, True)),
    "lost_timeout": (0.0, ("wall seconds without fleet state for an agent before it is marked lost (0: off)",
                           D, False, 0.0, 3600.0)),
}


class PlannerNode(Node):
    def __init__(self, parameter_overrides=None):
        super().__init__("coroute_planner", parameter_overrides=parameter_overrides or [])
        for name, (default, args) in PARAMS.items():
            self.declare_parameter(name, default, _descr(*args))
        self.add_on_set_parameters_callback(self._on_params)
        self.frame_id = self.get_parameter("frame_id").value
        self.state_file = self.get_parameter("state_file").value
        # the link to the fleet (docs/ROS.md, The link): events processed, and what the latched sync says
        self.inbox = EventInbox()
        self.sync_seq = 0
        self.answer = None  # to the last event the fleet waits on
        # {"t", "revision", "reason"} of the last replan the fleet was asked to hold for; it stays in the sync
        # after that revision is out (a fleet that has not got the plan yet keeps holding), None once refused
        self.hold = None
        self.verdict = None  # {"complete", "reason"} once the mission is over
        self._run = new_run_id()
        self._acks_due = False
        self._stopping = threading.Event()
        self._requests = 0  # request ids assigned to messages that carry none
        self._waiting_said = None  # revision at which we said the mission is stalled, not over
        self._save_lock = threading.Lock()
        self.model = self._load_model()
        self.sim_t = 0.0
        self.fleet_revision = 0
        self.fleet_state = {}
        self.latencies = []
        self.method_in_use = None
        self.fallback_reason = None
        self.planning = False
        self.complete = False
        self.last_accepted = None
        self.last_error = None
        self._markers_visited = -1
        self._failed_at = None  # horizon of the last replan that failed (no retry there at the end)
        self.horizon_s = None  # horizon of the replan under way
        self._last_seen = {}  # agent -> wall time it was last in /coroute/fleet/state
        self._fleet_clock = []  # (wall, mission time) samples from /coroute/fleet/state: the fleet's speed
        self._steps = {}  # agent -> last step index the fleet reported
        self._fleet_seen = None  # wall time of the last /coroute/fleet/state
        self._lost_replan_rev = None  # revision at which we last replanned on our own for lost agents
        self._jobs = queue.Queue()
        self._pub_lock = threading.Lock()
        self._paths = {}
        self.pub_status = self.create_publisher(String, C.STATUS, C.LATCHED)
        self.pub_plan = self.create_publisher(String, C.PLAN, C.LATCHED)
        self.pub_sync = self.create_publisher(String, C.SYNC, C.LATCHED)
        from visualization_msgs.msg import MarkerArray
        from diagnostic_msgs.msg import DiagnosticArray
        self.pub_markers = self.create_publisher(MarkerArray, C.MARKERS, C.LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, C.DIAGNOSTICS, 10)
        self.pub_results = self.create_publisher(String, C.RESULTS, C.RELIABLE)
        self.create_subscription(String, C.TASKS, self._on_tasks, C.RELIABLE)
        self.create_subscription(String, C.TEAM, self._on_team, C.RELIABLE)
        from geometry_msgs.msg import PointStamped, PoseArray
        self.create_subscription(PointStamped, C.CLICKED_POINT, self._on_clicked_point, C.RELIABLE)
        self.create_subscription(PoseArray, C.TASK_POSES, self._on_task_poses, C.RELIABLE)
        self._showing_team = True  # declared with the team in force; no change queued
        for name, key in TEAM_PARAMS.items():
            self.declare_parameter(name, list(getattr(self.model.team, key)), ParameterDescriptor(
                description=f"the {key[:-1].upper()}s in force; set it to queue a team change (as a team `set`)",
                type=ParameterType.PARAMETER_STRING_ARRAY), ignore_override=True)
        self._showing_team = False
        self.create_subscription(String, C.EVENTS, self._on_event, C.RELIABLE)
        self.create_subscription(String, C.FLEET_STATE, self._on_fleet_state, C.STREAM)
        self._timer = self.create_timer(self.get_parameter("status_period").value, self._periodic)
        self._ack_timer = self.create_timer(0.1, self._flush_acks)
        self._worker = threading.Thread(target=self._work, name="coroute-planner", daemon=True)
        self._worker.start()
        if self.model.current is None:
            self.planning = True
            self._jobs.put(("initial", 0.0, None))
        else:
            self.get_logger().info(f"resumed revision {self.model.current.number} from {self.state_file} "
                                   f"({len(self.model.pending)} change(s) queued)")
            self.latencies = [round(r.latency_s, 4) for r in self.model.history]
            self.complete = bool(self.verdict and self.verdict.get("complete"))
            self._publish_plan(self.model.current)
            if self.hold is not None and self.hold["revision"] > self.model.current.number:
                # the replan died with the old process: give it up at once rather than hold the fleet while the
                # policy loads again (seconds under load); the changes stay queued for the next recharge event
                self.get_logger().warning(f"the replan for revision {self.hold['revision']} died with the old "
                                          "process: releasing the fleet; its changes wait for the next recharge event")
                self.hold = None
                self._save()
        self._send_sync()  # latched: a fleet that holds for a replan that died with the old process is released
        self._publish_status()

    # ---- set-up ---------------------------------------------------------------------------
    def _load_model(self) -> MissionModel:
        if self.state_file and Path(self.state_file).exists():
            try:
                d = json.loads(Path(self.state_file).read_text())
                model = MissionModel.from_dict(d)
                self._load_link(d.get("link") or {})
                return model
            except (InputError, ValueError, KeyError, TypeError) as e:
                self.get_logger().error(f"cannot resume from {self.state_file}: {e}; starting afresh")
        path = self.get_parameter("instance_file").value
        if path:
            inst = Instance.load(path)
        else:
            vp = VehicleParams.from_dict({k: self.get_parameter(k).value for k in VehicleParams.ALL_FIELDS},
                                         "parameters")
            inst = parse_scenario(self.get_parameter("scenario").value, self.get_parameter("uavs").value,
                                  self.get_parameter("ugvs").value, vp, self.get_parameter("map_file").value)
        inst.frame_id = self.frame_id
        return MissionModel(inst)

    def _on_params(self, params):
        team = {}
        for p in params:
            if p.name == "method" and p.value not in registry.available_methods():
                return SetParametersResult(successful=False, reason=f"unknown method {p.value!r}; choose from "
                                           f"{', '.join(registry.available_methods())}")
            if p.name in TEAM_PARAMS:
                team[TEAM_PARAMS[p.name]] = list(p.value or [])
        if team and not self._showing_team:
            # the same change as a team `set` message: queued for the next recharge event, or refused now
            uavs, ugvs = self.model.projected_team()
            text = json.dumps({"op": "set", "uavs": team.get("uavs", uavs), "ugvs": team.get("ugvs", ugvs)})
            result = self._submit("parameters", self.model.submit_team, text)
            if result["status"] == "refused":
                return SetParametersResult(successful=False, reason=f"{result['field']}: {result['reason']}")
        return SetParametersResult(successful=True)

    def _show_team(self):
        """team.uavs and team.ugvs read the team in force (a `set` of them is queued, then in force)."""
        want = {"team.uavs": list(self.model.team.uavs), "team.ugvs": list(self.model.team.ugvs)}
        if all(list(self.get_parameter(k).value or []) == v for k, v in want.items()):
            return
        self._showing_team = True
        try:
            self.set_parameters([Parameter(k, Parameter.Type.STRING_ARRAY, v) for k, v in want.items()])
        finally:
            self._showing_team = False

    # ---- inputs (validate and queue only) ------------------------------------------------------
    def _on_tasks(self, msg):
        self._submit("tasks", self.model.submit_tasks, msg.data)

    def _on_team(self, msg):
        self._submit("team", self.model.submit_team, msg.data)

    def _on_clicked_point(self, msg):
        """RViz's Publish Point tool: one aerial task where the user clicked."""
        p = msg.point
        self._submit_tasks_at("clicked_point", msg.header.frame_id, [(p.x, p.y)], "click")

    def _on_task_poses(self, msg):
        """A PoseArray: one aerial task per pose."""
        self._submit_tasks_at("tasks/poses", msg.header.frame_id, [(q.position.x, q.position.y) for q in msg.poses],
                              "pose")

    def _submit_tasks_at(self, topic, frame_id, points, prefix):
        if frame_id != self.frame_id:
            self._result({"request_id": self._new_request_id(), "topic": topic, "status": "refused",
                          "field": "header.frame_id", "reason": f"must be the planner's frame {self.frame_id!r} "
                          f"(no transform is looked up), got {frame_id!r}"})
            return
        # ids from the position (to the cm): the same click twice changes nothing
        tasks = [{"id": f"{prefix}_{x:.2f}_{y:.2f}", "kind": "aerial", "x": x, "y": y} for x, y in points]
        self._submit(topic, self.model.submit_tasks, json.dumps({"op": "add", "tasks": tasks}))

    def _new_request_id(self) -> str:
        self._requests += 1
        return f"{self._run}-{self._requests}"

    def _submit(self, topic, fn, text) -> dict:
        """Validate and queue one message; publish its result (docs/ROS.md, Results) and return it."""
        rid = request_id_of(text) or self._new_request_id()
        result = {"request_id": rid, "topic": topic}
        try:
            out = fn(text, request_id=rid)
            self.last_accepted = {"topic": topic, **out, "time": round(time.time(), 3)}
            result.update(status="queued" if out["queued"] else "unchanged", **out)
            self.get_logger().info(f"{topic}: queued {out['queued']}, unchanged {out['unchanged']}")
            self._save()
        except InputError as e:
            if not isinstance(e, MessageError):
                self.model.refuse(topic, e.field, e.reason)
            result.update(status="refused", field=e.field, reason=e.reason)
            self.get_logger().warning(f"refused {topic} message: {e}")
        except Exception as e:  # never let a message kill the node
            self.model.refuse(topic, "message", f"internal error: {type(e).__name__}: {e}")
            result.update(status="refused", field="message", reason=f"internal error: {type(e).__name__}: {e}")
            self.get_logger().error(f"error handling {topic} message: {e!r}")
        self._result(result)
        self._publish_status()
        return result

    def _result(self, result: dict):
        if not self._stopping.is_set():
            self.pub_results.publish(C.string_msg({**result, "time": round(time.time(), 3)}))

    def _on_fleet_state(self, msg):
        try:
            d = json.loads(msg.data)
            self.sim_t = float(d.get("t", self.sim_t))
            self.fleet_state = d
            now = time.monotonic()
            timeout = float(self.get_parameter("lost_timeout").value)
            if self._fleet_seen is None or now - self._fleet_seen > 0.5 * timeout:
                for name in self._last_seen:  # no fleet yet, or the link to it was down: nobody could report
                    self._last_seen[name] = now
            self._fleet_seen = now
            self._fleet_clock = [c for c in self._fleet_clock if now - c[0] < 5.0] + [(now, self.sim_t)]
            cur = self.model.current
            for name, a in d.get("agents", {}).items():
                self._last_seen[name] = now
                self._progress(cur, name, a, d.get("revision"))
        except (ValueError, TypeError, AttributeError, KeyError):
            pass

    def _progress(self, cur, name, a, revision):
        """What the fleet says an agent has done (steps before `step` of its route): visits and a UGV's
        recharges heard again, e.g. after a restart that missed their events."""
        k = int(a.get("step", 0))
        if cur is None or revision != cur.number or self._steps.get(name) == k:
            return
        self._steps[name] = k
        steps = {**cur.plan.uavs, **cur.plan.ugvs}.get(name, [])
        for s in steps[:k]:
            self.model.report_visit(s.point)
        self.model.report_progress(name, k + (1 if a.get("mode") == "recharging" else 0))

    def _check_lost(self):
        timeout = float(self.get_parameter("lost_timeout").value)
        if timeout <= 0 or not self.fleet_state or self.complete:
            return
        now = time.monotonic()
        if self._fleet_seen is None or now - self._fleet_seen > 0.5 * timeout:
            return  # no fleet state at all: the link (or the fleet process) is down, not the agents
        cur = self.model.current
        if self.model.lost and self.model.has_pending() and cur is not None and self._lost_replan_rev != cur.number:
            self._replan_now("lost agents to plan around")  # e.g. resumed after a restart
        for name in list(self.model.team.uavs) + list(self.model.team.ugvs):
            seen = self._last_seen.setdefault(name, now)
            if now - seen > timeout and name not in self.model.lost:
                if self.model.mark_lost(name, f"silent for {now - seen:.1f} s"):
                    self.get_logger().warning(f"{name} silent for {now - seen:.1f} s: marked lost, its tasks "
                                              "are reassigned now")
                    self._save()
                    self._replan_now(f"{name} lost")
                else:
                    self._save()
                    if self.model.error:
                        self.get_logger().error(self.model.error)

    def _fleet_speed(self) -> float | None:
        """Mission seconds per wall second, as the fleet state shows it (None until measured)."""
        if len(self._fleet_clock) < 2 or self._fleet_clock[-1][0] - self._fleet_clock[0][0] < 0.2:
            return None
        (w0, t0), (w1, t1) = self._fleet_clock[0], self._fleet_clock[-1]
        return max(0.0, (t1 - t0) / (w1 - w0))

    def _replan_now(self, reason):
        """Replan without waiting for a recharge event (an agent was lost: UAVs may be waiting on it):
        at a horizon a little ahead of the fleet, which is asked to hold there."""
        cur = self.model.current
        if cur is None or self.planning or self.complete or not self.model.has_pending():
            return
        speed = self._fleet_speed()
        if speed is None:
            return  # e.g. just restarted: without the fleet's speed the hold could land in its past; next period
        hold = self.sim_t + max(60.0, 1.5 * speed)
        self._lost_replan_rev = cur.number
        self._start_replan(hold, reason)
        self._publish_status()

    def _start_replan(self, horizon_s, reason):
        """Ask the fleet to hold at `horizon_s` for the next revision, and plan it. The hold is saved
        before it is sent, so a planner restarted from its state file knows to release the fleet."""
        self.planning = True
        self.horizon_s = horizon_s
        self.hold = {"t": horizon_s, "revision": self._next_rev(), "reason": reason}
        self._save()
        self._send_sync()
        self._jobs.put(("replan", horizon_s, reason))

    def _on_event(self, msg):
        try:
            ev = json.loads(msg.data)
            if not isinstance(ev, dict) or not self.inbox.accept(ev):
                return  # a repeat, or out of order: the fleet sends every event again until we ack it
            self._acks_due = True
            etype = ev["type"]
            self.sim_t = max(self.sim_t, float(ev.get("t", 0.0)))
            if etype in ("visit", "recharge_start"):
                if not isinstance(ev.get("point"), str) or not isinstance(ev.get("agent"), str):
                    raise TypeError("point and agent must be strings")
            if etype == "recharge_start" and not isinstance(ev.get("ugv"), str):
                raise TypeError("ugv must be a string")
        except (ValueError, KeyError, TypeError, AttributeError):
            self.get_logger().warning("unreadable fleet event")
            return
        try:
            self._handle_event(ev, etype)
        except Exception as e:  # a strange event must not kill the node
            self.get_logger().error(f"error handling fleet event {etype!r}: {type(e).__name__}: {e}")

    def _handle_event(self, ev, etype):
        if etype == "visit" or etype == "recharge_start":
            self.model.report_visit(ev.get("point"))
        for who, key in (("agent", "step"), ("ugv", "ugv_step")):  # steps done (or under way: a recharge)
            if isinstance(ev.get(key), int) and isinstance(ev.get(who), str):
                self.model.report_progress(ev[who], ev[key] + (0 if etype == "visit" else 1))
        if etype == "violation":
            self.get_logger().error(f"fleet reports a broken rule: {ev.get('agent')}: {ev.get('rule')}: "
                                    f"{ev.get('message')}")
        if etype in ("recharge_start", "routes_done") and not ev.get("late"):
            self._answer(ev)  # a late event (a silent agent's, heard again) waits for no answer: it is past

    def _answer(self, ev):
        """Answer an event the fleet waits on: hold for a replan (changes are queued), or carry on;
        at `routes_done` also the verdict: complete only if every task has been reported visited."""
        cur = self.model.current
        hold = None
        gave_up = ev["type"] == "routes_done" and self._failed_at is not None and abs(self._failed_at - ev["t"]) < 1e-6
        if cur is not None and not self.planning and self.model.has_pending() and not gave_up:
            if ev["type"] == "recharge_start":
                # the fleet times the recharge through the kernel; without end_s, the longest one can last
                hold = float(ev.get("end_s", ev["t"] + rules_of(self.model.base).longest_recharge_s))
            else:
                hold = float(ev["t"])
        self.answer = {"event": ev.get("seq"), "hold_s": hold, "revision": None if hold is None else cur.number + 1}
        if ev["type"] == "routes_done" and hold is None and not self.planning:
            self._decide_end()
        if hold is not None:
            self._start_replan(hold, f"{ev['type']} of {ev.get('agent')} at {ev['t'] / 60:.1f} min")
        else:
            self._save()
            self._send_sync()
        self._publish_status()

    def _decide_end(self):
        """The fleet has run every route and nothing is queued: the mission is complete if every task
        was reported visited; failed if the remaining team cannot finish (status error); else not
        over (e.g. a silent agent not yet marked lost: its work is planned again once it is)."""
        remaining = self.model.counts()["remaining"]
        error = self.model.error or (self.last_error if self.model.lost else None)
        if remaining == 0:
            self.verdict = {"complete": True, "reason": None}
            self.complete = True
        elif error:
            self.verdict = {"complete": False, "reason": f"{remaining} task(s) unvisited: {error}"}
        elif self._waiting_said != self._current_number():
            self._waiting_said = self._current_number()
            self.get_logger().warning(f"nothing moves any more but {remaining} task(s) are not reported visited; "
                                      "waiting for the fleet (lost agents are planned around after lost_timeout)")

    # ---- the latched sync (docs/ROS.md, The link) --------------------------------------------------
    def _send_sync(self):
        if self._stopping.is_set():
            return
        with self._pub_lock:
            self.sync_seq += 1
            cur = self.model.current
            self.pub_sync.publish(C.string_msg(sync_message(
                self.sync_seq, self.inbox, self.answer, self.hold, None if cur is None else cur.number,
                self.verdict, self._run)))

    def _flush_acks(self):
        """Acknowledge the events processed since the last sync (saved first: an acked event is never lost)."""
        if self._acks_due:
            self._acks_due = False
            self._save()
            self._send_sync()

    def _link_dict(self) -> dict:
        return {"inbox": self.inbox.to_dict(), "sync_seq": self.sync_seq, "answer": self.answer,
                "hold": self.hold, "verdict": self.verdict}

    def _load_link(self, d: dict):
        self.inbox = EventInbox.from_dict(d.get("inbox"))
        self.sync_seq = int(d.get("sync_seq", 0))
        self.answer, self.hold, self.verdict = d.get("answer"), d.get("hold"), d.get("verdict")

    # ---- planning (worker thread) ----------------------------------------------------------------
    def _work(self):
        self._warm_up()
        while True:
            item = self._jobs.get()
            if item is None:
                return
            kind, horizon, reason = item
            try:
                self._plan_once(kind, horizon, reason)
            except Exception as e:  # keep the node alive and say why
                if self._stopping.is_set():
                    return
                self.get_logger().error(f"replan failed: {type(e).__name__}: {e}")
                self.last_error = f"{type(e).__name__}: {e}"
                self._release()
            finally:
                self.planning = False
                self._publish_status()

    def _warm_up(self):
        """Load the method's policy before any event needs a replan: a restarted planner that loaded
        it only on its first replan took seconds more, and a fleet that could not wait that long
        passed the horizon (the replan was dropped)."""
        model = self.get_parameter("model").value
        try:
            registry.warm_up(self.get_parameter("method").value, **({"model": model} if model else {}))
        except Exception as e:  # the first replan reports it (and falls back)
            self.get_logger().debug(f"warm-up: {type(e).__name__}: {e}")

    def _plan_once(self, kind, horizon, reason):
        t_start = time.perf_counter()  # latency of the whole replan: fold in, plan, check, persist
        try:
            job = self.model.initial_job() if kind == "initial" else self.model.prepare(horizon)
        except InputError as e:
            self._failed(type("J", (), {"revision": self._next_rev()})(), str(e))
            self.get_logger().warning(f"cannot fold the queued changes in: {e}")
            self._release()
            return
        t0 = time.perf_counter()
        # the budget is for the whole replan: what folding took, and a reserve for the check and the save
        budget = float(self.get_parameter("replan_time_budget").value)
        plan, used = self._run_planner(job.instance, max(0.05, (1.0 - BOOKKEEPING_SHARE) * budget - (t0 - t_start)))
        if self._stopping.is_set():
            return  # shutting down: the state file keeps the revision (and the hold) as they were
        latency = time.perf_counter() - t0
        if kind != "initial" and not self._fleet_holds_for(job.revision, horizon):
            # the fleet went past the horizon (it could not hold there): this plan would rewrite what
            # agents have done; the changes stay queued for the next recharge event or lost-agent check
            self.get_logger().warning(f"the fleet did not hold at {horizon / 60:.1f} min for revision "
                                      f"{job.revision}; dropped that replan, the changes stay queued")
            self._lost_replan_rev = None
            self._release()
            return
        try:
            with self.model.lock:  # persisted before anyone can see the new revision
                rev = self.model.accept(job, plan, latency, used)
                self._save()
        except InputError as e:
            if used != FALLBACK_METHOD:
                self.get_logger().warning(f"{used} plan refused ({e}); trying {FALLBACK_METHOD}")
                plan = fallback_plan(job.instance)
                latency = time.perf_counter() - t0
                try:
                    with self.model.lock:
                        rev = self.model.accept(job, plan, latency, FALLBACK_METHOD)
                        self._save()
                    self.fallback_reason = f"{used} plan refused: {e}"
                except InputError as e2:
                    self._failed(job, str(e2))
                    self._release()
                    return
            else:
                self._failed(job, str(e))
                self._release()
                return
        latency = time.perf_counter() - t_start
        self.latencies.append(round(latency, 4))
        if len(self.latencies) > LATENCIES_KEEP + 1:  # the initial plan's and the last ones: status stays small
            del self.latencies[1:-LATENCIES_KEEP]
        if self.last_error and self.last_error.startswith("replanning without"):
            self.last_error = None
        self.get_logger().info(f"revision {rev.number} ({used}, {latency * 1000:.0f} ms"
                               f"{', ' + reason if reason else ''}): predicted mission "
                               f"{rev.mission_time_s / 60:.1f} min")
        now = time.monotonic()
        for name in list(rev.instance.team.uavs) + list(rev.instance.team.ugvs):
            self._last_seen.setdefault(name, now)
        self._publish_plan(rev)
        self._send_sync()  # the fleet carries on once it has this revision (the hold names it)
        for c in self.model.folded:
            if c.msg.request_id:
                self._result({"request_id": c.msg.request_id, "topic": c.kind, "status": "folded",
                              "revision": rev.number})

    def _fleet_holds_for(self, revision, horizon_s, wait_s=1.0) -> bool:
        """False when /coroute/fleet/state shows the fleet past `horizon_s` without holding for
        `revision`. A fleet that reports no holds (or no state) contradicts nothing."""
        deadline = time.monotonic() + wait_s
        while True:
            fs = self.fleet_state
            if not fs or "hold" not in fs:
                return True
            hold = fs.get("hold") or {}
            if hold.get("revision") == revision and abs(float(hold.get("t", -1.0)) - horizon_s) < 1e-3:
                return True
            if float(fs.get("t", 0.0)) > horizon_s + 1e-3:
                return False
            if time.monotonic() > deadline:
                return True  # still before the horizon: the revision can take effect there
            time.sleep(0.02)

    def _failed(self, job_or_rev, reason):
        self.model.replan_failed(job_or_rev, reason)
        if self.model.lost:
            cur = self.model.current
            self.last_error = (f"replanning without the lost agent(s) {', '.join(sorted(self.model.lost))} failed: "
                               f"{reason}; keeping revision {cur.number if cur else None} as the best partial plan")
            self.get_logger().error(self.last_error)

    def _next_rev(self):
        return self._current_number() + 1

    def _current_number(self) -> int:
        cur = self.model.current
        return 0 if cur is None else cur.number

    def _run_planner(self, inst, time_limit: float):
        method = self.get_parameter("method").value
        opts = {"samples": int(self.get_parameter("samples").value), "time_limit": time_limit}
        model = self.get_parameter("model").value
        if model:
            opts["model"] = model
        plan, used = registry.plan_or_fallback(inst, method, **opts)  # the planner contract, with its fallback
        fb = plan.planner.get("fallback")
        self.fallback_reason = f"{method}: {fb}" if fb else None
        if fb:
            self.get_logger().warning(self.fallback_reason)
        self.method_in_use = used
        return plan, used

    def _release(self):
        """The replan the fleet holds for will not come: no hold any more (the revision stays)."""
        self._failed_at = self.horizon_s
        self.hold = None
        self._save()
        self._send_sync()

    # ---- outputs ---------------------------------------------------------------------------------
    def _publish_plan(self, rev):
        if self._stopping.is_set():
            return
        with self._pub_lock:
            alt = float(self.get_parameter("uav_altitude").value)
            from nav_msgs.msg import Path as PathMsg
            paths = C.agent_paths(rev.instance, rev.plan, rev.timelines, self.frame_id, alt)
            for name, path in paths.items():
                if name not in self._paths:
                    self._paths[name] = self.create_publisher(PathMsg, C.path_topic(name), C.LATCHED)
                self._paths[name].publish(path)
            self.pub_plan.publish(C.string_msg({
                "revision": rev.number, "effective_s": rev.effective_s, "committed": rev.committed,
                "mission_time_s": rev.mission_time_s, "method": rev.method, "latency_s": rev.latency_s,
                "new_tasks": list(rev.new_tasks), "active_team": self.model.team.to_dict(),
                "instance": rev.instance.to_dict(), "plan": rev.plan.to_dict()}))
            visited = self.model.visited_or_committed() & set(self.model.reported_visited)
            self.pub_markers.publish(C.markers(rev.instance, rev.plan, rev.timelines, visited, self.frame_id,
                                               alt, rev.effective_s))

    def status(self) -> dict:
        m = self.model
        with m.lock:
            cur = m.current
            d = {
                "t": round(self.sim_t, 3),
                "revision": None if cur is None else cur.number,
                "effective_s": None if cur is None else cur.effective_s,
                "predicted_mission_s": None if cur is None else round(cur.mission_time_s, 3),
                **m.counts(),
                "team": m.team.to_dict(),
                "replans": m.replans,
                "planning": self.planning,
                "replan_horizon_s": self.horizon_s if self.planning else None,
                "last_replan_latency_s": self.latencies[-1] if self.latencies else None,
                "latencies_s": list(self.latencies),
                "method": self.get_parameter("method").value,
                "method_in_use": self.method_in_use,
                "fallback": self.fallback_reason,
                "last_refusal": m.last_refusal,
                "last_accepted": self.last_accepted,
                "notes": m.notes[-5:],
                "lost": sorted(m.lost),
                "error": m.error or self.last_error,
                "mission_complete": self.complete,
                "pid": os.getpid(),
            }
        return d

    def _publish_status(self):
        if self._stopping.is_set():
            return
        st = self.status()
        self.pub_status.publish(C.string_msg(st))
        level = 2 if (self.model.error or (self.last_error and self.model.lost)) else (
            0 if not (st["fallback"] or st["error"]) else 1)
        msg = st["error"] or st["fallback"] or ("planning" if st["planning"] else "ok")
        self.pub_diag.publish(C.diagnostics("coroute planner", level, msg, {
            k: st[k] for k in ("revision", "predicted_mission_s", "visited", "remaining", "replans",
                               "last_replan_latency_s", "method_in_use")}, self.sim_t))

    def _periodic(self):
        self._check_lost()
        self._show_team()
        fs = self.fleet_state or {}
        if (self.verdict is None and fs.get("stalled") and fs.get("revision") == self._current_number()
                and not self.planning):
            if self.model.has_pending():
                # nothing moves any more and no event will come to fold the queued changes in (e.g. every
                # route ended while a replan ran, and that replan was dropped): replan now
                self._replan_now("the fleet has run its routes with changes queued")
            else:
                self._decide_end()  # nothing moves any more (e.g. the rest waits for the last UAV, which failed)
                if self.verdict is not None:
                    self._save()
                    self._send_sync()
        self._publish_status()
        cur = self.model.current
        n = len(self.model.reported_visited)
        if cur is not None and n != self._markers_visited and not self.planning:
            self._markers_visited = n  # fade visited points
            with self._pub_lock:
                self.pub_markers.publish(C.markers(cur.instance, cur.plan, cur.timelines,
                                                   set(self.model.reported_visited), self.frame_id,
                                                   float(self.get_parameter("uav_altitude").value), self.sim_t))

    def _save(self):
        if not self.state_file:
            return
        try:
            with self._save_lock:  # the executor and the worker both save; one temporary file name per process
                data = json.dumps({**self.model.to_dict(), "link": self._link_dict()})
                write_text_atomic(self.state_file, data)
        except OSError as e:
            self.get_logger().error(f"cannot save the mission to {self.state_file}: {e}")

    def stop(self):
        """Stop planning, wait for a change being saved (the model's lock), save, and leave the graph."""
        self._stopping.set()
        self._jobs.put(None)
        with self.model.lock:
            self._save()
        self.destroy_node()

    def destroy_node(self):
        self._stopping.set()  # a replan still under way publishes nothing any more
        self._jobs.put(None)
        return super().destroy_node()


def main(args=None):
    """Run the node until SIGINT or SIGTERM, then stop cleanly: exit status 0, the state file as the
    last completed change left it (a replan under way is given up; a restart plans it again)."""
    args = list(args if args is not None else sys.argv)
    if any(a in ("-h", "--help") for a in args[1:args.index("--ros-args") if "--ros-args" in args else None]):
        print(USAGE)
        return 0
    C.ensure_local_discovery()
    stop = threading.Event()
    # our own handlers: rclpy's would raise inside the executor while the worker thread is in torch,
    # and tearing the process down under a running torch thread aborts it
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    try:
        node = PlannerNode()
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        while not stop.is_set() and rclpy.ok():
            ex.spin_once(timeout_sec=0.1)
    except InputError as e:
        print(f"planner: error: {e}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.stop()
        if rclpy.ok():
            rclpy.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # the worker may still be deep in torch: no interpreter teardown under it


USAGE = """usage: planner [--ros-args -p NAME:=VALUE ... --params-file FILE -r FROM:=TO ...]

The coroute planner node (docs/ROS.md): keeps the mission, folds task and team changes in at
recharge events, publishes the plan per agent. Parameters: config/planner.yaml. Stops cleanly
on SIGINT or SIGTERM."""


if __name__ == "__main__":
    sys.exit(main())
