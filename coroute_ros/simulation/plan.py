"""The plan (docs/PROBLEM.md section 4): per-agent step sequences, read and written as `coroute.plan/1`."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..problem.errors import PlanError
from ..problem.instance import read_json

PLAN_SCHEMA = "coroute.plan/1"
VISIT, RECHARGE = "visit", "recharge"


@dataclass(frozen=True)
class Step:
    """A UAV step (`visit` a point, or `recharge` at `point` on UGV `partner`) or a UGV step
    (`recharge` UAV `partner` at `point`)."""

    action: str
    point: str
    partner: str | None = None

    def to_dict(self, agent_kind: str) -> dict:
        if self.action == VISIT:
            return {"visit": self.point}
        return {"recharge": self.point, ("ugv" if agent_kind == "uav" else "uav"): self.partner}


def visit(point: str) -> Step:
    return Step(VISIT, point)


def recharge(point: str, partner: str) -> Step:
    return Step(RECHARGE, point, partner)


@dataclass
class Plan:
    instance: str
    uavs: dict  # name -> list[Step]
    ugvs: dict  # name -> list[Step]
    mission_time_s: float | None = None
    planner: dict = field(default_factory=dict)
    timings: dict | None = None  # optional per-agent step times for display, from the simulator
    # optional per-agent, per-step what the world did (an executed plan): MEASURED keys, or None
    measured: dict | None = None

    def to_dict(self) -> dict:
        def steps(agent_kind, name, seq):
            out = []
            times = (self.timings or {}).get(name)
            for k, s in enumerate(seq):
                d = s.to_dict(agent_kind)
                if times is not None and k < len(times):
                    d.update({key: round(float(times[k][key]), 3) for key in ("arrive_s", "start_s", "end_s")})
                seen = (self.measured or {}).get(name)
                if seen is not None and k < len(seen) and seen[k]:
                    d["measured"] = {key: float(v) for key, v in seen[k].items()}
                out.append(d)
            return out

        return {
            "schema": PLAN_SCHEMA,
            "instance": self.instance,
            "planner": self.planner,
            "mission_time_s": None if self.mission_time_s is None else float(self.mission_time_s),
            "uavs": {n: steps("uav", n, s) for n, s in self.uavs.items()},
            "ugvs": {n: steps("ugv", n, s) for n, s in self.ugvs.items()},
        }

    def save(self, path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path) -> "Plan":
        return cls.from_dict(read_json(path, PlanError, "plan"))

    @classmethod
    def from_dict(cls, data) -> "Plan":
        if not isinstance(data, dict):
            raise PlanError("plan", "must be an object")
        if data.get("schema") != PLAN_SCHEMA:
            raise PlanError("schema", f"unknown schema {data.get('schema')!r}, expected {PLAN_SCHEMA!r}")
        instance = data.get("instance", "")
        if not isinstance(instance, str):
            raise PlanError("instance", "must be a string")
        planner = data.get("planner", {})
        if not isinstance(planner, dict):
            raise PlanError("planner", "must be an object")
        mt = data.get("mission_time_s")
        if mt is not None and (isinstance(mt, bool) or not isinstance(mt, (int, float)) or not math.isfinite(mt)):
            raise PlanError("mission_time_s", "must be a finite number")
        uavs, seen_u = _parse_routes(data.get("uavs", {}), "uavs", "ugv")
        ugvs, seen_g = _parse_routes(data.get("ugvs", {}), "ugvs", "uav")
        seen = {**seen_u, **seen_g}
        return cls(instance, uavs, ugvs, None if mt is None else float(mt), planner, None,
                   seen if any(any(m) for m in seen.values()) else None)


def _parse_routes(data, key: str, partner_key: str) -> dict:
    if not isinstance(data, dict):
        raise PlanError(key, "must be an object of agent name -> list of steps")
    out, measured = {}, {}
    for name, seq in data.items():
        fld = f"{key}.{name}"
        if not isinstance(seq, list):
            raise PlanError(fld, "must be a list of steps")
        steps = []
        measured[name] = []
        for k, s in enumerate(seq):
            sf = f"{fld}[{k}]"
            if not isinstance(s, dict):
                raise PlanError(sf, "must be an object")
            measured[name].append(_parse_measured(s.get("measured"), sf + ".measured"))
            if VISIT in s and key == "uavs":
                if not isinstance(s[VISIT], str):
                    raise PlanError(sf + ".visit", "must be a task id")
                steps.append(Step(VISIT, s[VISIT]))
            elif RECHARGE in s:
                if not isinstance(s[RECHARGE], str):
                    raise PlanError(sf + ".recharge", "must be a task id")
                partner = s.get(partner_key)
                if not isinstance(partner, str):
                    raise PlanError(f"{sf}.{partner_key}", f"a recharge step must name its {partner_key.upper()}")
                steps.append(Step(RECHARGE, s[RECHARGE], partner))
            else:
                allowed = "'visit' or 'recharge'" if key == "uavs" else "'recharge'"
                raise PlanError(sf, f"must be a {allowed} step")
        out[name] = steps
    return out, measured


MEASURED = ("leg_s", "leg_j", "drive_s", "recharge_s", "battery_after_j")  # docs/PROBLEM.md section 4


def _parse_measured(data, fld: str) -> dict | None:
    if data is None:
        return None
    if not isinstance(data, dict):
        raise PlanError(fld, "must be an object")
    for k, v in data.items():
        if k not in MEASURED:
            raise PlanError(f"{fld}.{k}", f"unknown; expected one of {', '.join(MEASURED)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise PlanError(f"{fld}.{k}", "must be a finite number >= 0")
    return {k: float(v) for k, v in data.items()}
