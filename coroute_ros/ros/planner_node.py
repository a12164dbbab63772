"""The planner node: keeps the mission, folds task and team changes in at recharge events, publishes
the plan per agent (docs/ROS.md).

What to do is the mission coordinator's (mission/coordinator.py, no ROS in it): this node declares
the parameters, subscribes and publishes, runs the timers and the planning worker, and saves the
state file. Callbacks only parse, validate and queue; planning runs on the worker thread, so the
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
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String

from ..storage.atomic_file import write_text_atomic
from ..mission.coordinator import MissionCoordinator, Outbox, PlannerSettings
from ..mission.model import MissionModel
from ..methods import registry
from ..problem.errors import InputError
from ..problem.generator import DISTRIBUTIONS, generate
from ..problem.instance import Instance
from ..planners.defaults import node_defaults
from ..problem.params import PARAM_HELP, VehicleParams
from . import interfaces
from .interfaces import BOOL, DOUBLE, INTEGER, STRING

SCENARIO_RE = re.compile(r"^U(\d+)G(\d+)(?:-(uniform|gaussian|rayleigh))?(?:-s(\d+))?$")
DEFAULTS = node_defaults()  # planners/defaults.py and problem/params.py: the one place defaults live
TEAM_PARAMS = {"team.uavs": "uavs", "team.ugvs": "ugvs"}
SETTINGS = ("method", "samples", "replan_time_budget", "model", "lost_timeout", "battery_reserve", "watch",
            "reserve_alarm", "max_delay_s", "learn_world", "energy_margin")  # PlannerSettings' fields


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



# name -> (default, descriptor args); defaults mirror config/planner.yaml
PARAMS = {
    "method": (DEFAULTS["method"], ("planning method from the registry; falls back to greedy-construct if unavailable",
                                    STRING)),
    "samples": (DEFAULTS["samples"], ("samples for sampling decoders (drl)", INTEGER, False, 1, 100000)),
    "replan_time_budget": (DEFAULTS["replan_time_budget"], ("wall-clock seconds a whole replan may take (a deadline)",
                                                            DOUBLE, False, 0.05, 600.0)),
    "model": ("", ("model file for the drl methods; empty: the shipped model", STRING)),
    "frame_id": ("map", ("frame of every pose and marker", STRING, True)),
    "instance_file": ("", ("coroute.instance/1 file to plan; empty: use scenario", STRING, True)),
    "scenario": ("U45G15-uniform-s0", ("generated scenario UxGy[-dist][-sSEED] when no instance_file", STRING, True)),
    "map_file": ("", ("roads file (coroute.roads/1, `coroute map import`) the scenario is generated on; empty: the "
                      "paper's roads", STRING, True)),
    "uavs": (2, ("UAVs of the initial team (scenario only)", INTEGER, True, 1, 64)),
    "ugvs": (1, ("UGVs of the initial team (scenario only)", INTEGER, True, 1, 64)),
    # vehicle parameters of a scenario (an instance file brings its own): docs/PROBLEM.md section 2
    **{k: (DEFAULTS[k], (f"{PARAM_HELP[k][1]} ({PARAM_HELP[k][0]}; scenario only)", DOUBLE, True, lo, hi))
       for k, lo, hi in (("uav_speed", 0.1, 100.0), ("ugv_speed", 0.1, 100.0), ("uav_battery_j", 1.0, 1e9),
                         ("uav_power_w", 1.0, 1e6), ("recharge_s", 0.0, 1e6), ("recharge_min_s", 0.0, 1e6))},
    "recharge_model": (DEFAULTS["recharge_model"], (f"{PARAM_HELP['recharge_model'][1]} (scenario only)", STRING,
                                                    True)),
    "uav_altitude": (50.0, ("z of UAV poses between take-off and landing (display only)", DOUBLE, False, 0.0, 10000.0)),
    "status_period": (1.0, ("seconds between periodic status messages", DOUBLE, True, 0.05, 60.0)),
    "state_file": ("", ("persist the mission here on every change and resume from it at start; empty: off", STRING,
                        True)),
    "lost_timeout": (0.0, ("wall seconds without fleet state for an agent before it is marked lost (0: off)",
                           DOUBLE, False, 0.0, 3600.0)),
    # a world that is not the model (docs/ROS.md): the reserve every landing keeps, and the watch
    "battery_reserve": (DEFAULTS["battery_reserve"], ("share of the UAV battery every landing keeps, for every "
                                                      "later revision (a scenario is drawn within its reach)",
                                                      DOUBLE, False, 0.0, 0.499)),
    "watch": (True, ("replan between recharge events when a landing is predicted low or late", BOOL)),
    "reserve_alarm": (DEFAULTS["reserve_alarm"], ("the watch replans when a UAV is predicted to land with less than "
                                                  "this share of its battery", DOUBLE, False, 0.0, 0.5)),
    "max_delay_s": (DEFAULTS["max_delay_s"], ("the watch replans when a UAV is predicted to land this many mission "
                                              "seconds behind the plan", DOUBLE, False, 1.0, 86400.0)),
    "energy_margin": (DEFAULTS["energy_margin"], ("plans draw this share more per metre than the model until the "
                                                  "fleet's legs have measured the noise", DOUBLE, False, 0.0, 1.0)),
    "learn_world": (True, ("replan from the fleet's reported state and the vehicles as measured, not the plan's "
                           "prediction", BOOL)),
}


class PlannerNode(Node):
    """The ROS side of the planner: parameters, topics, timers and the planning worker. What to do
    is the coordinator's (mission/coordinator.py); this node turns its outboxes into messages."""

    def __init__(self, parameter_overrides=None):
        super().__init__("coroute_planner", parameter_overrides=parameter_overrides or [])
        for name, (default, args) in PARAMS.items():
            self.declare_parameter(name, default, interfaces.parameter_descriptor(*args))
        self.add_on_set_parameters_callback(self._on_params)
        self.add_post_set_parameters_callback(self._follow_settings)
        self.frame_id = self.get_parameter("frame_id").value
        self.state_file = self.get_parameter("state_file").value
        self._stopping = threading.Event()
        self._save_lock = threading.Lock()
        self._pub_lock = threading.Lock()
        self._sync_sent = 0  # seq of the last sync published (a sync built earlier on another thread is stale)
        self.coordinator = self._load()
        self.model = self.coordinator.model
        self._jobs = queue.Queue()
        self._paths = {}
        self.pub_status = self.create_publisher(String, interfaces.STATUS, interfaces.LATCHED)
        self.pub_plan = self.create_publisher(String, interfaces.PLAN, interfaces.LATCHED)
        self.pub_sync = self.create_publisher(String, interfaces.SYNC, interfaces.LATCHED)
        from visualization_msgs.msg import MarkerArray
        from diagnostic_msgs.msg import DiagnosticArray
        self.pub_markers = self.create_publisher(MarkerArray, interfaces.MARKERS, interfaces.LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, interfaces.DIAGNOSTICS, 10)
        self.pub_results = self.create_publisher(String, interfaces.RESULTS, interfaces.RELIABLE)
        self.create_subscription(String, interfaces.TASKS, self._on_tasks, interfaces.RELIABLE)
        self.create_subscription(String, interfaces.TEAM, self._on_team, interfaces.RELIABLE)
        from geometry_msgs.msg import PointStamped, PoseArray
        self.create_subscription(PointStamped, interfaces.CLICKED_POINT, self._on_clicked_point, interfaces.RELIABLE)
        self.create_subscription(PoseArray, interfaces.TASK_POSES, self._on_task_poses, interfaces.RELIABLE)
        self._showing_team = True  # declared with the team in force; no change queued
        for name, key in TEAM_PARAMS.items():
            self.declare_parameter(name, list(getattr(self.model.team, key)), ParameterDescriptor(
                description=f"the {key[:-1].upper()}s in force; set it to queue a team change (as a team `set`)",
                type=ParameterType.PARAMETER_STRING_ARRAY), ignore_override=True)
        self._showing_team = False
        self.create_subscription(String, interfaces.EVENTS, self._on_event, interfaces.RELIABLE)
        self.create_subscription(String, interfaces.FLEET_STATE, self._on_fleet_state, interfaces.STREAM)
        self._timer = self.create_timer(self.get_parameter("status_period").value, self._periodic)
        self._ack_timer = self.create_timer(0.1, lambda: self._send(self.coordinator.flush_acks()))
        self._worker = threading.Thread(target=self._work, name="coroute-planner", daemon=True)
        self._worker.start()
        if self.model.current is not None:
            self.get_logger().info(f"resumed revision {self.model.current.number} from {self.state_file} "
                                   f"({len(self.model.pending)} change(s) queued)")
        self._send(self.coordinator.start())

    # ---- set-up ---------------------------------------------------------------------------
    def _settings(self) -> PlannerSettings:
        return PlannerSettings(**{name: self.get_parameter(name).value for name in SETTINGS})

    def _load(self) -> MissionCoordinator:
        options = {"settings": self._settings(), "frame_id": self.frame_id,
                   "persist": self._write_state if self.state_file else None}
        if self.state_file and Path(self.state_file).exists():
            try:
                return MissionCoordinator.from_dict(json.loads(Path(self.state_file).read_text()), **options)
            except (InputError, ValueError, KeyError, TypeError) as e:
                self.get_logger().error(f"cannot resume from {self.state_file}: {e}; starting afresh")
        path = self.get_parameter("instance_file").value
        if path:
            inst = Instance.load(path)
        else:
            vp = VehicleParams.from_dict({k: self.get_parameter(k).value for k in VehicleParams.ALL_FIELDS},
                                         "parameters").with_reserve(self.get_parameter("battery_reserve").value)
            inst = parse_scenario(self.get_parameter("scenario").value, self.get_parameter("uavs").value,
                                  self.get_parameter("ugvs").value, vp, self.get_parameter("map_file").value)
        inst.frame_id = self.frame_id
        return MissionCoordinator(MissionModel(inst), **options)

    def _on_params(self, params):
        team = {}
        for p in params:
            if p.name == "method" and p.value not in registry.available_methods():
                return SetParametersResult(successful=False, reason=f"unknown method {p.value!r}; choose from "
                                           f"{', '.join(registry.available_methods())}")
            if p.name in TEAM_PARAMS:
                team[TEAM_PARAMS[p.name]] = list(p.value or [])
            if p.name == "battery_reserve" and hasattr(self, "coordinator"):
                try:  # tried on the mission: refused (and nothing changed) if a task would be out of reach
                    self.coordinator.set_battery_reserve(float(p.value))
                except InputError as e:
                    return SetParametersResult(successful=False, reason=f"{e.field}: {e.reason}")
        if team and not self._showing_team:
            # the same change as a team `set` message: queued for the next recharge event, or refused now
            uavs, ugvs = self.model.projected_team()
            text = json.dumps({"op": "set", "uavs": team.get("uavs", uavs), "ugvs": team.get("ugvs", ugvs)})
            out = self.coordinator.submit_team(text, topic="parameters")
            self._send(out)
            result = out.results[0]
            if result["status"] == "refused":
                return SetParametersResult(successful=False, reason=f"{result['field']}: {result['reason']}")
        return SetParametersResult(successful=True)

    def _follow_settings(self, params):
        """Parameters the coordinator plans and watches by take effect once set."""
        for p in params:
            if p.name in SETTINGS:
                setattr(self.coordinator.settings, p.name, p.value)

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

    # ---- inputs ------------------------------------------------------------------------------------
    def _on_tasks(self, msg):
        self._send(self.coordinator.submit_tasks(msg.data))

    def _on_team(self, msg):
        self._send(self.coordinator.submit_team(msg.data))

    def _on_clicked_point(self, msg):
        """RViz's Publish Point tool: one aerial task where the user clicked."""
        p = msg.point
        self._send(self.coordinator.submit_tasks_at("clicked_point", msg.header.frame_id, [(p.x, p.y)], "click"))

    def _on_task_poses(self, msg):
        """A PoseArray: one aerial task per pose."""
        self._send(self.coordinator.submit_tasks_at("tasks/poses", msg.header.frame_id,
                                                    [(q.position.x, q.position.y) for q in msg.poses], "pose"))

    def _on_event(self, msg):
        self._send(self.coordinator.on_event(msg.data))

    def _on_fleet_state(self, msg):
        self._send(self.coordinator.on_fleet_state(msg.data))

    def _periodic(self):
        out = self.coordinator.tick()
        self._show_team()
        self._send(out)

    # ---- planning (worker thread) ----------------------------------------------------------------
    def _work(self):
        self._send(self.coordinator.warm_up())
        while True:
            job = self._jobs.get()
            if job is None:
                return
            out = self.coordinator.run_job(job)
            try:
                self._send(out)
            except Exception as e:  # the next replan needs this thread: say why and go on
                if self._stopping.is_set():
                    return
                self.get_logger().error(f"publishing what a replan decided failed: {type(e).__name__}: {e}")

    # ---- outputs ---------------------------------------------------------------------------------
    def _send(self, out: Outbox):
        """Publish what the coordinator decided (Outbox says the order), then queue its replans."""
        for level, text in out.logs:
            self._log(level, text)
        if self._stopping.is_set():
            return
        with self._pub_lock:
            alt = float(self.get_parameter("uav_altitude").value)
            for release in out.plans:
                self._publish_plan(release, alt)
            for m in out.markers:
                rev = m.revision
                self.pub_markers.publish(interfaces.markers(rev.instance, rev.plan, rev.timelines, m.visited,
                                                            self.frame_id,
                                                   alt, m.t_s))
            for sync in out.syncs:
                if sync["seq"] > self._sync_sent:
                    self._sync_sent = sync["seq"]
                    self.pub_sync.publish(interfaces.string_msg(sync))
            for result in out.results:
                self.pub_results.publish(interfaces.string_msg(result))
        if out.status:
            self._publish_status()
        for job in out.jobs:
            self._jobs.put(job)

    def _log(self, level: str, text: str):
        # one call per level: rclpy's logger refuses a second severity from the same line
        log = self.get_logger()
        if level == "debug":
            log.debug(text)
        elif level == "info":
            log.info(text)
        elif level == "warning":
            log.warning(text)
        else:
            log.error(text)

    def _publish_plan(self, release, alt):
        from nav_msgs.msg import Path as PathMsg
        rev = release.revision
        paths = interfaces.agent_paths(rev.instance, rev.plan, rev.timelines, self.frame_id, alt)
        for name, path in paths.items():
            if name not in self._paths:
                self._paths[name] = self.create_publisher(PathMsg, interfaces.path_topic(name), interfaces.LATCHED)
            self._paths[name].publish(path)
        self.pub_plan.publish(interfaces.string_msg(release.message()))
        self.pub_markers.publish(interfaces.markers(rev.instance, rev.plan, rev.timelines, release.visited,
                                                    self.frame_id,
                                           alt, rev.effective_s))

    def _publish_status(self):
        if self._stopping.is_set():
            return
        st = self.coordinator.status()
        self.pub_status.publish(interfaces.string_msg(st))
        level, message, values = self.coordinator.health(st)
        self.pub_diag.publish(interfaces.diagnostics("coroute planner", level, message, values, self.coordinator.sim_t))

    def _write_state(self, state: dict):
        try:
            with self._save_lock:  # one temporary file name per process
                write_text_atomic(self.state_file, json.dumps(state))
        except OSError as e:
            self.get_logger().error(f"cannot save the mission to {self.state_file}: {e}")

    def stop(self):
        """Stop planning, wait for a change being saved (the model's lock), save, and leave the graph."""
        self._stopping.set()
        self.coordinator.stop()
        self._jobs.put(None)
        self.coordinator.save()
        self.destroy_node()

    def destroy_node(self):
        self._stopping.set()  # a replan still under way publishes nothing any more
        self.coordinator.stop()
        self._jobs.put(None)
        return super().destroy_node()


def main(args=None):
    """Run the node until SIGINT or SIGTERM, then stop cleanly: exit status 0, the state file as the
    last completed change left it (a replan under way is given up; a restart plans it again)."""
    args = list(args if args is not None else sys.argv)
    if any(a in ("-h", "--help") for a in args[1:args.index("--ros-args") if "--ros-args" in args else None]):
        print(USAGE)
        return 0
    interfaces.ensure_local_discovery()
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
