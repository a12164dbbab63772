"""The JSON carried in std_msgs/String on the task and team topics (docs/ROS.md), parsed and checked.

Parsing here is purely syntactic (types, finite numbers, names); whether a message fits the
mission (road network, reach, duplicate ids, team composition) is decided by `MissionModel`.
Every refusal is an `InputError(field, reason)`.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass

from ..problem.errors import InputError

# Agent names become ROS graph names (coroute/<agent>/path): a valid name token, letter first, letters
# and digits with single underscores between them, at most NAME_MAX characters.
NAME_MAX = 40
NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9]*(_[A-Za-z0-9]+)*$")
ID_MAX = 64
REQUEST_ID_MAX = 64
MESSAGE_MAX_BYTES = 1_000_000
TASKS_PER_MESSAGE = 1000
TEAM_MAX = 64  # agents of each kind in one message
TASK_OPS = ("add", "remove")
TEAM_OPS = ("set", "add", "remove")
KINDS = ("aerial", "ground")


class MessageError(InputError):
    """A task or team message that is refused; `field` names the offending part."""


@dataclass(frozen=True)
class TaskSpec:
    id: str
    kind: str
    x: float | None = None
    y: float | None = None
    road_node: int | None = None
    lat: float | None = None  # aerial tasks on a real map (the instance has a `geo` block)
    lon: float | None = None


@dataclass(frozen=True)
class TaskMessage:
    op: str  # add | remove
    tasks: tuple = ()  # TaskSpec, for add
    ids: tuple = ()  # for remove
    request_id: str | None = None  # the sender's, echoed in its results


@dataclass(frozen=True)
class TeamMessage:
    op: str  # set | add | remove
    uavs: tuple = ()
    ugvs: tuple = ()
    request_id: str | None = None


def _loads(text) -> object:
    if not isinstance(text, str):
        raise MessageError("message", "must be a JSON string")
    if len(text) > MESSAGE_MAX_BYTES:
        raise MessageError("message", "longer than 1 MB")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as e:
        msg = getattr(e, "msg", "too deeply nested")
        where = f" (line {e.lineno}, column {e.colno})" if isinstance(e, json.JSONDecodeError) else ""
        raise MessageError("message", f"malformed JSON{where}: {msg}") from None


def _number(v, fld: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise MessageError(fld, f"must be a number, got {type(v).__name__}")
    if not math.isfinite(v):
        raise MessageError(fld, f"must be finite, got {v}")
    if abs(v) > 1e9:
        raise MessageError(fld, f"is out of range ({v})")
    return float(v)


def _id(v, fld: str) -> str:
    if (not isinstance(v, str) or not v or len(v) > ID_MAX or not v.isprintable() or v.strip() != v
            or "/" in v):
        raise MessageError(fld, f"must be a printable string of 1..{ID_MAX} characters without '/' or "
                           "surrounding spaces")
    return v


def _name(v, fld: str) -> str:
    if not isinstance(v, str) or len(v) > NAME_MAX or not NAME_RE.match(v):
        raise MessageError(fld, f"agent names are ROS name tokens: a letter first, then letters and digits with "
                           f"single underscores between them, at most {NAME_MAX} characters; got {v!r}")
    return v


def request_id_of(text) -> str | None:
    """The `request_id` of a task or team message, if it is readable (so a refusal can echo it)."""
    try:
        d = json.loads(text) if isinstance(text, str) and len(text) <= MESSAGE_MAX_BYTES else None
    except (ValueError, RecursionError):
        return None
    rid = d.get("request_id") if isinstance(d, dict) else None
    return rid if isinstance(rid, str) and 0 < len(rid) <= REQUEST_ID_MAX and rid.isprintable() else None


def _request_id(d: dict):
    if "request_id" not in d:
        return None
    v = d["request_id"]
    if not isinstance(v, str) or not v or len(v) > REQUEST_ID_MAX or not v.isprintable():
        raise MessageError("request_id", f"must be a printable string of 1..{REQUEST_ID_MAX} characters")
    return v


def _task(d, fld: str) -> TaskSpec:
    if not isinstance(d, dict):
        raise MessageError(fld, "must be an object")
    unknown = sorted(set(d) - {"id", "kind", "x", "y", "road_node", "lat", "lon"})
    if unknown:
        raise MessageError(f"{fld}.{unknown[0]}", "unknown field")
    if "id" not in d:
        raise MessageError(f"{fld}.id", "missing")
    tid = _id(d["id"], f"{fld}.id")
    kind = d.get("kind")
    if kind not in KINDS:
        raise MessageError(f"{fld}.kind", f"must be 'aerial' or 'ground', got {kind!r}")
    x = y = node = lat = lon = None
    if "lat" in d or "lon" in d:
        if kind != "aerial":
            raise MessageError(f"{fld}.{'lat' if 'lat' in d else 'lon'}", "only aerial tasks take latitude/longitude")
        for k in ("lat", "lon"):
            if k not in d:
                raise MessageError(f"{fld}.{k}", "missing")
        lat, lon = _number(d["lat"], f"{fld}.lat"), _number(d["lon"], f"{fld}.lon")
    if "x" in d or "y" in d or (kind == "aerial" and lat is None):
        for k in ("x", "y"):
            if k not in d:
                raise MessageError(f"{fld}.{k}", "missing")
        x, y = _number(d["x"], f"{fld}.x"), _number(d["y"], f"{fld}.y")
    if "road_node" in d:
        if kind != "ground":
            raise MessageError(f"{fld}.road_node", "only ground tasks name a road node")
        node = d["road_node"]
        if isinstance(node, bool) or not isinstance(node, int):
            raise MessageError(f"{fld}.road_node", "must be an integer")
    if kind == "ground" and node is None and x is None:
        raise MessageError(fld, "a ground task needs road_node or x and y of a road node")
    return TaskSpec(tid, kind, x, y, node, lat, lon)


def parse_task_message(text) -> TaskMessage:
    """`{"op": "add", "tasks": [...]}`, a single task object (an add), or `{"op": "remove", "ids": [...]}`."""
    d = _loads(text)
    if not isinstance(d, dict):
        raise MessageError("message", "must be a JSON object")
    if "op" not in d and "id" in d:  # a bare task object
        rid = _request_id(d)
        return TaskMessage("add", (_task({k: v for k, v in d.items() if k != "request_id"}, "task"),),
                           request_id=rid)
    op = d.get("op")
    if op not in TASK_OPS:
        raise MessageError("op", f"must be one of {', '.join(TASK_OPS)}, got {op!r}")
    unknown = sorted(set(d) - {"op", "tasks", "ids", "request_id"})
    if unknown:
        raise MessageError(unknown[0], "unknown field")
    rid = _request_id(d)
    if op == "add":
        tasks = d.get("tasks")
        if not isinstance(tasks, list) or not tasks:
            raise MessageError("tasks", "must be a non-empty list of tasks")
        if len(tasks) > TASKS_PER_MESSAGE:
            raise MessageError("tasks", f"at most {TASKS_PER_MESSAGE} tasks per message")
        specs = tuple(_task(t, f"tasks[{i}]") for i, t in enumerate(tasks))
        seen = {}
        for i, s in enumerate(specs):
            if s.id in seen and seen[s.id] != s:
                raise MessageError(f"tasks[{i}].id", f"duplicate id {s.id!r} with other coordinates in one message")
            seen[s.id] = s
        return TaskMessage("add", tuple(dict.fromkeys(specs)), request_id=rid)
    ids = d.get("ids")
    if not isinstance(ids, list) or not ids:
        raise MessageError("ids", "must be a non-empty list of task ids")
    if len(ids) > TASKS_PER_MESSAGE:
        raise MessageError("ids", f"at most {TASKS_PER_MESSAGE} ids per message")
    return TaskMessage("remove", ids=tuple(dict.fromkeys(_id(v, f"ids[{i}]") for i, v in enumerate(ids))),
                       request_id=rid)


def parse_team_message(text) -> TeamMessage:
    """`{"op": "set"|"add"|"remove", "uavs": [...], "ugvs": [...]}` (op defaults to set)."""
    d = _loads(text)
    if not isinstance(d, dict):
        raise MessageError("message", "must be a JSON object")
    unknown = sorted(set(d) - {"op", "uavs", "ugvs", "request_id"})
    if unknown:
        raise MessageError(unknown[0], "unknown field")
    rid = _request_id(d)
    op = d.get("op", "set")
    if op not in TEAM_OPS:
        raise MessageError("op", f"must be one of {', '.join(TEAM_OPS)}, got {op!r}")
    out = {}
    names = set()
    for key in ("uavs", "ugvs"):
        v = d.get(key, [])
        if not isinstance(v, list):
            raise MessageError(key, "must be a list of agent names")
        if len(v) > TEAM_MAX:
            raise MessageError(key, f"at most {TEAM_MAX} agents")
        items = []
        for i, n in enumerate(v):
            n = _name(n, f"{key}[{i}]")
            if n in names:
                raise MessageError(f"{key}[{i}]", f"agent {n!r} named twice")
            names.add(n)
            items.append(n)
        out[key] = tuple(items)
    if op == "set":
        if not out["uavs"]:
            raise MessageError("uavs", "a team with no UAV: at least one UAV is needed")
        if not out["ugvs"]:
            raise MessageError("ugvs", "a team with no UGV: at least one UGV is needed")
    elif not out["uavs"] and not out["ugvs"]:
        raise MessageError("message", f"'{op}' names no agent")
    return TeamMessage(op, out["uavs"], out["ugvs"], rid)


def task_message(tasks: list, op: str = "add") -> str:
    """Build a task message (for the CLI and tests)."""
    if op == "remove":
        return json.dumps({"op": "remove", "ids": list(tasks)})
    return json.dumps({"op": "add", "tasks": list(tasks)})


def team_message(op: str, uavs=(), ugvs=()) -> str:
    return json.dumps({"op": op, "uavs": list(uavs), "ugvs": list(ugvs)})
