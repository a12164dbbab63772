"""The problem instance (docs/PROBLEM.md section 3) as code: tasks, team, parameters, mid-mission state.

`Instance.from_dict` is the one place a `coroute.instance/1` document is validated; every refusal
is an `InstanceError` naming the field.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .rules import rules_of
from .errors import InstanceError
from .geodesy import GeoFrame, parse_geo
from .params import VehicleParams
from .roads import RoadNetwork

INSTANCE_SCHEMA = "coroute.instance/1"
GROUND, AERIAL = "ground", "aerial"


@dataclass(frozen=True)
class Task:
    id: str
    kind: str  # GROUND or AERIAL
    x: float
    y: float
    road_node: int | None = None

    @property
    def is_ground(self) -> bool:
        return self.kind == GROUND

    def to_dict(self) -> dict:
        if self.is_ground:
            return {"id": self.id, "kind": GROUND, "road_node": self.road_node}
        return {"id": self.id, "kind": AERIAL, "x": float(self.x), "y": float(self.y)}


@dataclass(frozen=True)
class Team:
    uavs: tuple
    ugvs: tuple
    # agents that failed mid-mission (marked lost): their routes end where they stopped, so a UAV of
    # them need not end on a UGV; what they did before still counts (docs/ROS.md, Reliability)
    failed: tuple = ()

    def to_dict(self) -> dict:
        d = {"uavs": list(self.uavs), "ugvs": list(self.ugvs)}
        if self.failed:
            d["failed"] = list(self.failed)
        return d


@dataclass(frozen=True)
class UavState:
    at: str
    ready_s: float
    battery_j: float


@dataclass(frozen=True)
class UgvState:
    at_node: int
    ready_s: float


@dataclass(frozen=True)
class MissionState:
    time_s: float
    visited: frozenset
    uavs: dict  # name -> UavState
    ugvs: dict  # name -> UgvState

    def to_dict(self) -> dict:
        return {
            "time_s": float(self.time_s),
            "visited": sorted(self.visited),
            "uavs": {k: {"at": v.at, "ready_s": float(v.ready_s), "battery_j": float(v.battery_j)}
                     for k, v in self.uavs.items()},
            "ugvs": {k: {"at_node": int(v.at_node), "ready_s": float(v.ready_s)}
                     for k, v in self.ugvs.items()},
        }


@dataclass
class Instance:
    name: str
    params: VehicleParams
    roads: RoadNetwork
    tasks: list
    depot: str
    team: Team
    state: MissionState | None = None
    frame_id: str = "map"
    geo: GeoFrame | None = None  # set for real maps: positions convert to and from latitude/longitude
    _index: dict = field(init=False, repr=False)

    def __post_init__(self):
        self._index = {t.id: i for i, t in enumerate(self.tasks)}

    # ---- lookups -------------------------------------------------------------------------
    def index(self, task_id: str) -> int:
        return self._index[task_id]

    def has_task(self, task_id: str) -> bool:
        return task_id in self._index

    def task(self, task_id: str) -> Task:
        return self.tasks[self._index[task_id]]

    @cached_property
    def positions(self) -> np.ndarray:
        """[n, 2] task positions in metres."""
        return np.array([[t.x, t.y] for t in self.tasks], dtype=float).reshape(-1, 2)

    @cached_property
    def is_ground(self) -> np.ndarray:
        return np.array([t.is_ground for t in self.tasks], dtype=bool)

    @cached_property
    def ground_indices(self) -> np.ndarray:
        return np.flatnonzero(self.is_ground)

    @cached_property
    def flight_distances(self) -> np.ndarray:
        """[n, n] straight-line distances between task points (metres)."""
        p = self.positions
        return np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])

    @cached_property
    def road_nodes(self) -> np.ndarray:
        """[n] road node of each task, -1 for aerial tasks."""
        return np.array([t.road_node if t.is_ground else -1 for t in self.tasks], dtype=np.int64)

    @property
    def counts(self) -> tuple:
        """(aerial, ground) task counts."""
        g = int(self.is_ground.sum())
        return len(self.tasks) - g, g

    # ---- start of planning -----------------------------------------------------------------
    def start_visited(self) -> set:
        """Task ids that need no further visit at the start of planning."""
        if self.state is None:
            return {self.depot}
        done = set(self.state.visited) | {self.depot}
        done |= {u.at for u in self.state.uavs.values()}
        return done

    def uav_start(self, name: str) -> UavState:
        if self.state is not None and name in self.state.uavs:
            return self.state.uavs[name]
        return UavState(self.depot, 0.0, self.params.uav_battery_j)

    def ugv_start(self, name: str) -> UgvState:
        if self.state is not None and name in self.state.ugvs:
            return self.state.ugvs[name]
        return UgvState(self.task(self.depot).road_node, 0.0)

    def start_time(self) -> float:
        return 0.0 if self.state is None else float(self.state.time_s)

    # ---- serialisation -----------------------------------------------------------------------
    def to_dict(self) -> dict:
        out = {
            "schema": INSTANCE_SCHEMA,
            "name": self.name,
            "frame_id": self.frame_id,
            "params": self.params.to_dict(),
            "roads": self.roads.to_dict(),
            "tasks": [t.to_dict() for t in self.tasks],
            "depot": self.depot,
            "team": self.team.to_dict(),
            "state": None if self.state is None else self.state.to_dict(),
        }
        if self.geo is not None:
            out["geo"] = self.geo.to_dict()
        return out

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> "Instance":
        return cls.from_dict(read_json(path, InstanceError, "instance"))

    @classmethod
    def from_dict(cls, data) -> "Instance":
        return _parse_instance(data)

    def with_state(self, state: MissionState | None, team: Team | None = None,
                   tasks: list | None = None) -> "Instance":
        """A copy for replanning; validated like a loaded file."""
        d = self.to_dict()
        if team is not None:
            d["team"] = team.to_dict()
        if tasks is not None:
            d["tasks"] = [t.to_dict() for t in tasks]
        d["state"] = None if state is None else state.to_dict()
        return Instance.from_dict(d)


def read_json(path, error_type, what: str):
    """Read a JSON file or raise `error_type` with one clear line."""
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise error_type(str(path), f"cannot read {what} file: {e.strerror or e}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise error_type(str(path), f"not valid JSON (line {e.lineno}, column {e.colno}): {e.msg}") from None


# ---- validation helpers -------------------------------------------------------------------
def _number(value, fld: str, minimum: float | None = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InstanceError(fld, "must be a number")
    if not math.isfinite(value):
        raise InstanceError(fld, f"must be finite, got {value}")
    if minimum is not None and value < minimum:
        raise InstanceError(fld, f"must be >= {minimum}, got {value}")
    return float(value)


def _integer(value, fld: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InstanceError(fld, "must be an integer")
    return value


def _string(value, fld: str) -> str:
    if not isinstance(value, str) or not value:
        raise InstanceError(fld, "must be a non-empty string")
    return value


def _obj(value, fld: str) -> dict:
    if not isinstance(value, dict):
        raise InstanceError(fld, "must be an object")
    return value


def _list(value, fld: str) -> list:
    if not isinstance(value, list):
        raise InstanceError(fld, "must be a list")
    return value


def _required(d: dict, key: str, prefix: str = ""):
    if key not in d:
        raise InstanceError(f"{prefix}{key}", "missing")
    return d[key]


def parse_roads(data) -> RoadNetwork:
    """The `roads` block (also the network of a `coroute.roads/1` file)."""
    return _parse_roads(data)


def _parse_roads(data) -> RoadNetwork:
    d = _obj(data, "roads")
    nodes = _list(_required(d, "nodes", "roads."), "roads.nodes")
    if not nodes:
        raise InstanceError("roads.nodes", "must not be empty")
    xy = []
    for i, node in enumerate(nodes):
        fld = f"roads.nodes[{i}]"
        if not isinstance(node, list) or len(node) != 2:
            raise InstanceError(fld, "must be [x, y]")
        xy.append([_number(node[0], fld, None), _number(node[1], fld, None)])
    edges, lengths = [], []
    for i, edge in enumerate(_list(_required(d, "edges", "roads."), "roads.edges")):
        fld = f"roads.edges[{i}]"
        if not isinstance(edge, list) or len(edge) not in (2, 3):
            raise InstanceError(fld, "must be [from, to] or [from, to, length_m]")
        a, b = (_integer(e, fld) for e in edge[:2])
        if not (0 <= a < len(xy) and 0 <= b < len(xy)) or a == b:
            raise InstanceError(fld, f"must join two different nodes among 0..{len(xy) - 1}")
        edges.append((a, b))
        lengths.append(_edge_length(edge[2], fld, xy[a], xy[b]) if len(edge) == 3 else None)
    shapes = _parse_shapes(d.get("shapes"), len(edges))
    node_ids = d.get("node_ids")
    if node_ids is not None:
        _list(node_ids, "roads.node_ids")
        if len(node_ids) != len(xy):
            raise InstanceError("roads.node_ids", f"must have one id per node ({len(xy)}), got {len(node_ids)}")
        for i, v in enumerate(node_ids):
            _integer(v, f"roads.node_ids[{i}]")
        if len(set(node_ids)) != len(node_ids):
            raise InstanceError("roads.node_ids", "ids must be unique")
    return RoadNetwork(np.array(xy), edges, lengths, shapes, node_ids)


def _edge_length(value, fld: str, a: list, b: list) -> float:
    """A road is never shorter than the straight line between its ends (slack for projection rounding)."""
    length = _number(value, fld + "[2]")
    straight = math.hypot(a[0] - b[0], a[1] - b[1])
    if length < straight * 0.999 - 0.5:
        raise InstanceError(fld + "[2]", f"length {length:.1f} m is shorter than the straight line "
                            f"between its ends ({straight:.1f} m)")
    return length


def _parse_shapes(data, edge_count: int):
    """Optional `roads.shapes`: per edge, null or the [x, y] points the road passes between its ends."""
    if data is None:
        return None
    _list(data, "roads.shapes")
    if len(data) != edge_count:
        raise InstanceError("roads.shapes", f"must have one entry per edge ({edge_count}), got {len(data)}")
    out = []
    for i, shape in enumerate(data):
        if shape is None:
            out.append(None)
            continue
        pts = []
        for j, p in enumerate(_list(shape, f"roads.shapes[{i}]")):
            fld = f"roads.shapes[{i}][{j}]"
            if not isinstance(p, list) or len(p) != 2:
                raise InstanceError(fld, "must be [x, y]")
            pts.append([_number(p[0], fld, None), _number(p[1], fld, None)])
        out.append(pts or None)
    return out


def aerial_position(t: dict, fld: str, geo: GeoFrame | None) -> tuple:
    """x/y metres, or lat/lon degrees when the instance has a `geo` block."""
    if "lat" in t or "lon" in t:
        if geo is None:
            raise InstanceError(fld + (".lat" if "lat" in t else ".lon"),
                                "latitude/longitude needs a `geo` block in the instance (a real map)")
        lat = _required(t, "lat", fld + ".")
        lon = _required(t, "lon", fld + ".")
        x, y = geo.to_xy(lat, lon, fld)
        if "x" in t or "y" in t:
            gx = _number(_required(t, "x", fld + "."), fld + ".x", None)
            gy = _number(_required(t, "y", fld + "."), fld + ".y", None)
            if math.hypot(gx - x, gy - y) > 1.0:
                raise InstanceError(fld, f"x/y ({gx:.1f}, {gy:.1f}) and lat/lon ({x:.1f}, {y:.1f} in the map "
                                    "frame) disagree by more than 1 m")
        return x, y
    x = _number(_required(t, "x", fld + "."), fld + ".x", None)
    y = _number(_required(t, "y", fld + "."), fld + ".y", None)
    return x, y


def _parse_tasks(data, roads: RoadNetwork, geo: GeoFrame | None = None) -> list:
    tasks, seen = [], set()
    for i, t in enumerate(_list(data, "tasks")):
        fld = f"tasks[{i}]"
        _obj(t, fld)
        tid = _string(_required(t, "id", fld + "."), fld + ".id")
        if tid in seen:
            raise InstanceError(fld + ".id", f"duplicate id {tid!r}")
        seen.add(tid)
        kind = _required(t, "kind", fld + ".")
        if kind == GROUND:
            node = _integer(_required(t, "road_node", fld + "."), fld + ".road_node")
            if not 0 <= node < roads.size:
                raise InstanceError(fld + ".road_node", f"ground task {tid!r} is off the road: no node {node}")
            x, y = roads.nodes[node]
            tasks.append(Task(tid, GROUND, float(x), float(y), node))
        elif kind == AERIAL:
            x, y = aerial_position(t, fld, geo)
            tasks.append(Task(tid, AERIAL, x, y))
        else:
            raise InstanceError(fld + ".kind", f"must be 'ground' or 'aerial', got {kind!r}")
    if not tasks:
        raise InstanceError("tasks", "must not be empty")
    return tasks


def _parse_team(data) -> Team:
    d = _obj(data, "team")
    names = set()
    out = {}
    for key in ("uavs", "ugvs"):
        items = _list(_required(d, key, "team."), f"team.{key}")
        if not items:
            raise InstanceError(f"team.{key}", "empty team: at least one is needed")
        for j, n in enumerate(items):
            _string(n, f"team.{key}[{j}]")
            if n in names:
                raise InstanceError(f"team.{key}[{j}]", f"duplicate agent name {n!r}")
            names.add(n)
        out[key] = tuple(items)
    failed = _list(d.get("failed", []), "team.failed")
    for j, n in enumerate(failed):
        if n not in names:
            raise InstanceError(f"team.failed[{j}]", f"{n!r} is not an agent of the team")
    return Team(out["uavs"], out["ugvs"], tuple(failed))


def _parse_state(data, tasks_by_id: dict, roads: RoadNetwork, team: Team, params: VehicleParams):
    if data is None:
        return None
    d = _obj(data, "state")
    time_s = _number(_required(d, "time_s", "state."), "state.time_s")
    visited = set()
    for j, v in enumerate(_list(d.get("visited", []), "state.visited")):
        if not isinstance(v, str) or v not in tasks_by_id:
            raise InstanceError(f"state.visited[{j}]", f"unknown task id {v!r}")
        visited.add(v)
    uavs, ugvs = {}, {}
    for name, u in _obj(d.get("uavs", {}), "state.uavs").items():
        fld = f"state.uavs.{name}"
        if name not in team.uavs:
            raise InstanceError(fld, "not a UAV of the team")
        _obj(u, fld)
        at = _required(u, "at", fld + ".")
        if not isinstance(at, str) or at not in tasks_by_id:
            raise InstanceError(fld + ".at", f"unknown task id {at!r}")
        ready = _number(_required(u, "ready_s", fld + "."), fld + ".ready_s")
        battery = _number(_required(u, "battery_j", fld + "."), fld + ".battery_j")
        if battery > params.uav_battery_j + 1e-6:
            raise InstanceError(fld + ".battery_j", f"exceeds the battery capacity {params.uav_battery_j}")
        uavs[name] = UavState(at, ready, battery)
    for name, g in _obj(d.get("ugvs", {}), "state.ugvs").items():
        fld = f"state.ugvs.{name}"
        if name not in team.ugvs:
            raise InstanceError(fld, "not a UGV of the team")
        _obj(g, fld)
        node = _integer(_required(g, "at_node", fld + "."), fld + ".at_node")
        if not 0 <= node < roads.size:
            raise InstanceError(fld + ".at_node", f"no road node {node}")
        ready = _number(_required(g, "ready_s", fld + "."), fld + ".ready_s")
        ugvs[name] = UgvState(node, ready)
    return MissionState(time_s, frozenset(visited), uavs, ugvs)


def _parse_instance(data) -> Instance:
    d = _obj(data, "instance")
    schema = d.get("schema")
    if schema != INSTANCE_SCHEMA:
        raise InstanceError("schema", f"unknown schema {schema!r}, expected {INSTANCE_SCHEMA!r}")
    name = d.get("name", "instance")
    if not isinstance(name, str):
        raise InstanceError("name", "must be a string")
    frame_id = d.get("frame_id", "map")
    if not isinstance(frame_id, str) or not frame_id:
        raise InstanceError("frame_id", "must be a non-empty string")
    params = VehicleParams.from_dict(d.get("params"))
    roads = _parse_roads(_required(d, "roads"))
    geo = parse_geo(d.get("geo"))
    tasks = _parse_tasks(_required(d, "tasks"), roads, geo)
    by_id = {t.id: t for t in tasks}
    depot = _required(d, "depot")
    if not isinstance(depot, str) or depot not in by_id:
        raise InstanceError("depot", f"unknown task id {depot!r}")
    if not by_id[depot].is_ground:
        raise InstanceError("depot", f"{depot!r} must be a ground task")
    team = _parse_team(_required(d, "team"))
    state = _parse_state(d.get("state"), by_id, roads, team, params)
    instance = Instance(name, params, roads, tasks, depot, team, state, frame_id, geo)
    _check_reachable(instance)
    return instance


def _check_reachable(inst: Instance) -> None:
    """Refuse instances no plan can serve: aerial points out of reach, ground points off the depot's roads."""
    depot_node = inst.task(inst.depot).road_node
    road_d = inst.roads.distances
    ground = inst.ground_indices
    for gi in ground:
        t = inst.tasks[gi]
        if not math.isfinite(road_d[depot_node, t.road_node]):
            raise InstanceError(f"tasks[{gi}].road_node", f"ground task {t.id!r} is not connected to the depot by road")
    rules = rules_of(inst)
    nearest = inst.flight_distances[:, ground].min(axis=1)
    keeping = f" keeping the {inst.params.battery_reserve:.0%} battery reserve" if rules.reserve_j else ""
    for i, t in enumerate(inst.tasks):
        if not t.is_ground and not rules.within_reach(nearest[i]):
            raise InstanceError(f"tasks[{i}]", f"aerial task {t.id!r} is unreachable: {nearest[i]:.0f} m from the "
                                f"nearest ground point, a round trip{keeping} needs <= {rules.task_radius_m:.0f} m")
    if inst.state is not None:
        for name, u in inst.state.uavs.items():
            need = nearest[inst.index(u.at)] * inst.params.energy_per_m
            if u.battery_j + 1e-6 < need:
                raise InstanceError(f"state.uavs.{name}.battery_j",
                                    f"{u.battery_j:.0f} J cannot reach any ground point from {u.at!r} (needs "
                                    f"{need:.0f} J)")
