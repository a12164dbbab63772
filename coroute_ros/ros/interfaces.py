"""Topic names, QoS profiles, parameter descriptors and message conversion shared by the planner,
the mock fleet and the CLI.

Mission time is seconds since the start of the mission; the mock fleet publishes it on `clock`,
and every stamp here is that time (sec + nanosec).
"""
from __future__ import annotations

import json
import math
import os

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from ..problem.rules import rules_of

# Relative names: `-r __ns:=/team_a` on a node (or `--namespace` on a coroute command) moves every
# topic of its mission under /team_a; in the root namespace they resolve to /coroute/..., /clock, ...
NS = "coroute"
TASKS = f"{NS}/tasks"
TEAM = f"{NS}/team"
STATUS = f"{NS}/status"
PLAN = f"{NS}/plan"
MARKERS = f"{NS}/markers"
SYNC = f"{NS}/planner/sync"
EVENTS = f"{NS}/fleet/events"
FLEET_STATE = f"{NS}/fleet/state"
EXECUTED = f"{NS}/fleet/executed"
RESULTS = f"{NS}/results"
TASK_POSES = f"{NS}/tasks/poses"
CLICKED_POINT = "clicked_point"  # what RViz's Publish Point tool sends
DIAGNOSTICS = "diagnostics"
CLOCK = "clock"


def path_topic(agent: str) -> str:
    return f"{NS}/{agent}/path"


def odom_topic(agent: str) -> str:
    return f"{NS}/{agent}/odom"


def battery_topic(agent: str) -> str:
    return f"{NS}/{agent}/battery"


# Latched: late joiners get the last message (paths, plan, status, markers, executed mission).
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# A reader of latched topics that wants every message, not only the latest: it gets the last one on
# joining, and keeps up to 100 that arrive in a burst (a hold and its release within milliseconds).
LATCHED_READER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Commands and events: every message matters, none is replayed to late joiners.
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
# Sensor streams (odometry, battery): the standard sensor-data profile (best effort, keep last 5), so
# RViz and rosbag take them with their defaults and a slow reader never holds the fleet back.
SENSOR = qos_profile_sensor_data
# Streams the planner reads (fleet state) and the clock.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)


# the parameter types the nodes declare
DOUBLE, INTEGER, STRING, BOOL = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER,
                                 ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_BOOL)


def parameter_descriptor(text: str, kind: int, read_only: bool = False, lo=None, hi=None, step=None):
    """A node parameter's descriptor: its description, type, and for numbers the range [lo, hi]
    (`ros2 param describe` shows it; a value outside is refused)."""
    d = ParameterDescriptor(description=text, type=kind, read_only=read_only)
    if kind == ParameterType.PARAMETER_DOUBLE and lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if kind == ParameterType.PARAMETER_INTEGER and lo is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=int(step or 1))]
    return d


def local_env(domain_id: int | None = None) -> dict:
    """Environment for child processes: DDS on localhost only, our domain id."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def ensure_local_discovery():
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def stamp(seconds: float):
    from builtin_interfaces.msg import Time

    seconds = max(0.0, float(seconds)) if math.isfinite(seconds) else 0.0
    sec = int(seconds)
    nsec = int(round((seconds - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return Time(sec=sec, nanosec=nsec)


def seconds(t) -> float:
    return t.sec + t.nanosec * 1e-9


def string_msg(obj) -> "object":
    from std_msgs.msg import String

    return String(data=json.dumps(obj, separators=(",", ":"), allow_nan=False))


# ---- plan -> nav_msgs/Path -------------------------------------------------------------------
def agent_paths(instance, plan, timelines: dict, frame_id: str, altitude_m: float) -> dict:
    """agent -> nav_msgs/Path of its whole route in the current revision.

    UAV: the start pose, then one pose per visit at z = altitude_m stamped with the planned arrival,
    and each recharge stop as two poses at z = 0: landing (planned arrival) and take-off (planned
    end of the recharge). UGV: one pose per road node passed (z = 0, stamped with the planned
    arrival) and each recharge stop as two poses at the same point: arrival and end of recharge.
    Headings (orientation) point along the next leg. Markers and the /coroute/plan topic name the
    partner of each recharge."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    out = {}

    def pose(x, y, z, t):
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.header.stamp = stamp(t)
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = float(x), float(y), float(z)
        ps.pose.orientation.w = 1.0
        return ps

    for name in instance.team.uavs:
        s0 = instance.uav_start(name)
        t0 = instance.task(s0.at)
        poses = [pose(t0.x, t0.y, 0.0 if t0.is_ground else altitude_m, s0.ready_s)]
        for step, tl in zip(plan.uavs.get(name, []), timelines.get(name, [])):
            task = instance.task(step.point)
            if step.action == "recharge":
                poses.append(pose(task.x, task.y, 0.0, tl.arrive_s))
                poses.append(pose(task.x, task.y, 0.0, tl.end_s))
            else:
                poses.append(pose(task.x, task.y, altitude_m, tl.arrive_s))
        out[name] = poses
    rules = rules_of(instance)
    for name in instance.team.ugvs:
        s0 = instance.ugv_start(name)
        x, y = instance.roads.nodes[s0.at_node]
        poses = [pose(x, y, 0.0, s0.ready_s)]
        for step, tl in zip(plan.ugvs.get(name, []), timelines.get(name, [])):
            nodes = tl.road_path or []
            if nodes[1:]:  # every node passed and every point of the true road shape, stamped by the kernel
                for t, bx, by, _ in rules.drive_waypoints(instance.roads, nodes, tl.depart_s)[1:]:
                    poses.append(pose(bx, by, 0.0, t))
            task = instance.task(step.point)
            if not nodes[1:]:
                poses.append(pose(task.x, task.y, 0.0, tl.arrive_s))
            poses.append(pose(task.x, task.y, 0.0, tl.end_s))
        out[name] = poses
    for name, poses in out.items():
        for a, b in zip(poses, poses[1:]):
            dx = b.pose.position.x - a.pose.position.x
            dy = b.pose.position.y - a.pose.position.y
            if dx or dy:
                yaw = math.atan2(dy, dx)
                a.pose.orientation.z, a.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        path = Path()
        path.header.frame_id = frame_id
        path.header.stamp = stamp(poses[0].header.stamp.sec if poses else 0.0)
        path.poses = poses
        out[name] = path
    return out


# ---- markers -----------------------------------------------------------------------------------
COLORS = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74),
          (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81)]


def markers(instance, plan, timelines: dict, visited: set, frame_id: str, altitude_m: float, t_s: float):
    """MarkerArray: task points (visited ones translucent), roads, each agent's route, recharge stops."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    arr = MarkerArray()
    clear = Marker()
    clear.action = Marker.DELETEALL
    arr.markers.append(clear)
    mid = [0]

    def marker(ns, mtype, rgb, alpha, scale):
        m = Marker()
        m.header.frame_id = frame_id
        m.header.stamp = stamp(t_s)
        m.ns, m.type, m.action = ns, mtype, Marker.ADD
        mid[0] += 1
        m.id = mid[0]
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = m.scale.z = float(scale)
        m.color.r, m.color.g, m.color.b = rgb
        m.color.a = float(alpha)
        arr.markers.append(m)
        return m

    roads = marker("roads", Marker.LINE_LIST, (0.3, 0.3, 0.3), 1.0, 60.0)
    for k in range(len(instance.roads.edges)):  # the true road shape (a straight edge is one segment)
        line = instance.roads.edge_polyline_by_index(k)
        for (ax, ay), (bx, by) in zip(line, line[1:]):
            roads.points += [Point(x=float(ax), y=float(ay), z=0.0), Point(x=float(bx), y=float(by), z=0.0)]
    for kind, mtype, rgb in (("aerial", Marker.SPHERE_LIST, (0.1, 0.1, 0.8)), ("ground", Marker.CUBE_LIST, (0.1, 0.6,
                                                                                                            0.1))):
        for done in (True, False):
            m = marker(f"tasks/{kind}/{'visited' if done else 'open'}", mtype, rgb, 0.25 if done else 1.0, 250.0)
            for t in instance.tasks:
                if t.kind == kind and (t.id in visited) == done:
                    m.points.append(Point(x=t.x, y=t.y, z=altitude_m if kind == "aerial" else 0.0))
    agents = list(instance.team.uavs) + list(instance.team.ugvs)
    for i, name in enumerate(agents):
        rgb = COLORS[i % len(COLORS)]
        is_uav = name in instance.team.uavs
        line = marker(f"route/{name}", Marker.LINE_STRIP, rgb, 0.9, 40.0 if is_uav else 120.0)
        stops = marker(f"recharge/{name}", Marker.SPHERE_LIST, rgb, 0.8, 300.0)
        steps = (plan.uavs if is_uav else plan.ugvs).get(name, [])
        if is_uav:
            s0 = instance.task(instance.uav_start(name).at)
            line.points.append(Point(x=s0.x, y=s0.y, z=0.0))
        else:
            x, y = instance.roads.nodes[instance.ugv_start(name).at_node]
            line.points.append(Point(x=float(x), y=float(y), z=0.0))
        for step, tl in zip(steps, timelines.get(name, [])):
            task = instance.task(step.point)
            nodes = tl.road_path or []
            if not is_uav and nodes[1:]:  # along the true road shape
                line.points += [Point(x=x, y=y, z=0.0) for _, x, y, _ in
                                rules_of(instance).drive_waypoints(instance.roads, nodes, tl.depart_s)[1:]]
            z = altitude_m if (is_uav and step.action == "visit") else 0.0
            line.points.append(Point(x=task.x, y=task.y, z=z))
            if step.action == "recharge":
                stops.points.append(Point(x=task.x, y=task.y, z=0.0))
        if len(line.points) < 2:
            line.points.append(line.points[0])
        label = marker(f"label/{name}", Marker.TEXT_VIEW_FACING, rgb, 1.0, 400.0)
        label.pose.position = line.points[0]
        label.text = name
    return arr


def diagnostics(name: str, level: int, message: str, values: dict, t_s: float):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    arr = DiagnosticArray()
    arr.header.stamp = stamp(t_s)
    st = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id="coroute")
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return arr
