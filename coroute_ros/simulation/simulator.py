"""The plan simulator: the single judge of feasibility and mission time (docs/PROBLEM.md section 5).

Every rule it applies is problem/rules.py's (legs, battery, UGV drives, recharges, the
start-airborne rule, recharge pairing); this module only orders the events.

Recharges are the only coupling between agents: each one joins a UAV step to a UGV step, and its
start is max(UAV landing, UGV arrival, end of that UGV's previous recharge). Resolving recharges
whenever both sides are ready gives the same times in any order, so the loop below is a fixed
point over that dependency graph; what is left unresolved at the end is a deadlock or a mismatch.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..problem.instance import Instance
from .plan import RECHARGE, VISIT, Plan
from ..problem.rules import BATTERY_SLACK_J, pair_recharges, rules_of

__all__ = ["BATTERY_SLACK_J", "MISSION_TIME_TOLERANCE_S", "SimResult", "StepTiming", "Violation", "simulate"]
MISSION_TIME_TOLERANCE_S = 0.1


@dataclass(frozen=True)
class Violation:
    agent: str
    step: int | None  # index into the agent's list, None for the whole plan or agent
    rule: str
    message: str

    def __str__(self) -> str:
        where = self.agent if self.step is None else f"{self.agent} step {self.step}"
        return f"{where}: {self.rule}: {self.message}"


@dataclass
class StepTiming:
    action: str
    point: str
    partner: str | None
    depart_s: float  # left the previous point
    arrive_s: float
    start_s: float  # recharge start (= arrive for a visit)
    end_s: float
    battery_j: float | None = None  # UAV: battery on arrival, before any recharge
    road_path: list | None = None  # UGV: road nodes driven to get here

    def as_dict(self) -> dict:
        return {"arrive_s": self.arrive_s, "start_s": self.start_s, "end_s": self.end_s}


@dataclass
class SimResult:
    mission_time_s: float
    timelines: dict  # agent -> list[StepTiming], only the steps that were reached
    violations: list = field(default_factory=list)
    visited: set = field(default_factory=set)

    @property
    def feasible(self) -> bool:
        return not self.violations

    def summary(self) -> str:
        return f"mission time {self.mission_time_s / 60:.2f} min, " + (
            "feasible" if self.feasible else f"{len(self.violations)} violation(s)")


def battery_message(rules, point: str, battery_j: float) -> str:
    """Why a leg to `point` that leaves `battery_j` breaks the battery rule."""
    if rules.reserve_j and battery_j >= -BATTERY_SLACK_J:
        return f"battery below the reserve flying to {point}: {battery_j:.1f} J left, {rules.reserve_j:.1f} J kept"
    return f"battery depleted flying to {point}: {battery_j:.1f} J left"


class _Uav:
    def __init__(self, name, inst: Instance, steps):
        start = inst.uav_start(name)
        self.name, self.steps = name, steps
        self.pos = inst.index(start.at)
        self.t = start.ready_s
        self.battery = start.battery_j
        self.k = 0  # next step
        self.landing = None  # (arrive_s, battery on arrival) while waiting at a recharge step
        self.timeline = []
        self.airborne_at_start = rules_of(inst).must_land_at_start(bool(inst.is_ground[self.pos]), start.battery_j)


class _Ugv:
    def __init__(self, name, inst: Instance, steps):
        start = inst.ugv_start(name)
        self.name, self.steps = name, steps
        self.node, self.t, self.k = start.at_node, start.ready_s, 0
        self.timeline = []


def simulate(inst: Instance, plan: Plan, check_claim: bool = True) -> SimResult:
    rules = rules_of(inst)
    violations: list = []
    visited = set(inst.start_visited())
    fly = inst.flight_distances
    road = inst.roads.distances

    for name in plan.uavs:
        if name not in inst.team.uavs:
            violations.append(Violation(name, None, "unknown_agent", "not a UAV of the team"))
    for name in plan.ugvs:
        if name not in inst.team.ugvs:
            violations.append(Violation(name, None, "unknown_agent", "not a UGV of the team"))
    uavs = {n: _Uav(n, inst, list(plan.uavs.get(n, []))) for n in inst.team.uavs}
    ugvs = {n: _Ugv(n, inst, list(plan.ugvs.get(n, []))) for n in inst.team.ugvs}
    _check_steps(inst, uavs, ugvs, violations)
    _check_pairing(uavs, ugvs, violations)
    if violations:
        # Structural errors make times meaningless; report them alone.
        return SimResult(float("nan"), {}, violations, visited)

    seen = plan.measured or {}

    def world(name, k) -> dict:
        """What the world did at step k of `name` (an executed plan), else {}: the model's times stand."""
        steps = seen.get(name)
        return (steps[k] if steps is not None and k < len(steps) else None) or {}

    def advance_uav(u: _Uav):
        """Fly visit steps until the next recharge step (landing there) or the end."""
        while u.k < len(u.steps):
            s = u.steps[u.k]
            j = inst.index(s.point)
            d = fly[u.pos, j]
            w = world(u.name, u.k)
            depart, arrive = u.t, u.t + w.get("leg_s", rules.flight_s(d))
            u.battery -= w.get("leg_j", rules.energy_j(d))
            if not rules.battery_ok(u.battery):
                violations.append(Violation(u.name, u.k, "battery", battery_message(rules, s.point, u.battery)))
            if s.action == RECHARGE:
                u.landing = (depart, arrive, u.battery)
                u.pos = j
                return
            u.timeline.append(StepTiming(VISIT, s.point, None, depart, arrive, arrive, arrive, u.battery))
            visited.add(s.point)
            u.pos, u.t, u.k = j, arrive, u.k + 1

    for u in uavs.values():
        advance_uav(u)
    progress = True
    while progress:
        progress = False
        for g in ugvs.values():
            while g.k < len(g.steps):
                s = g.steps[g.k]
                u = uavs[s.partner]
                if u.landing is None or u.steps[u.k].partner != g.name:
                    break  # the UAV has not reached this recharge yet
                point = inst.task(s.point)
                drive = road[g.node, point.road_node]
                g_arrive = g.t + world(g.name, g.k).get("drive_s", rules.drive_s(drive))
                u_depart, u_arrive, u_battery = u.landing
                start, end = rules.recharge(u_arrive, g_arrive, u_battery)
                w = world(u.name, u.k)
                end = start + w.get("recharge_s", end - start)
                path = inst.roads.path(g.node, point.road_node)
                g.timeline.append(StepTiming(RECHARGE, s.point, u.name, g.t, g_arrive, start, end, None, path))
                u.timeline.append(StepTiming(RECHARGE, s.point, g.name, u_depart, u_arrive, start, end, u_battery))
                visited.add(s.point)
                g.node, g.t, g.k = point.road_node, end, g.k + 1
                u.t, u.battery, u.k, u.landing = end, min(w.get("battery_after_j", rules.full_j),
                                                          rules.full_j), u.k + 1, None
                advance_uav(u)
                progress = True

    stuck = [a for a in list(uavs.values()) + list(ugvs.values()) if a.k < len(a.steps)]
    if stuck:
        waits = ", ".join(f"{a.name} at step {a.k} waits for {a.steps[a.k].partner}" for a in stuck)
        for a in stuck:
            violations.append(Violation(a.name, a.k, "deadlock", f"agents wait on each other in a cycle ({waits})"))
    for u in uavs.values():
        flew = bool(u.steps) or u.airborne_at_start
        if flew and u.name not in inst.team.failed and (not u.steps or u.steps[-1].action != RECHARGE) and not stuck:
            violations.append(Violation(u.name, len(u.steps) - 1 if u.steps else None, "final_recharge",
                                        "the UAV flew but does not end with a recharge on a UGV"))
    missing = [t.id for t in inst.tasks if t.id not in visited]
    if missing and not stuck:
        shown = ", ".join(missing[:10]) + (" ..." if len(missing) > 10 else "")
        violations.append(Violation("plan", None, "unvisited", f"{len(missing)} task(s) never visited: {shown}"))

    end_times = [inst.start_time()] + [a.t for a in list(uavs.values()) + list(ugvs.values())]
    mission = float(max(end_times))
    if check_claim and plan.mission_time_s is not None and not stuck:
        if abs(plan.mission_time_s - mission) > MISSION_TIME_TOLERANCE_S:
            violations.append(Violation("plan", None, "mission_time",
                                        f"claims {plan.mission_time_s:.1f} s, recomputed {mission:.1f} s"))
    timelines = {a.name: a.timeline for a in list(uavs.values()) + list(ugvs.values())}
    return SimResult(mission, timelines, violations, visited)


def _check_steps(inst: Instance, uavs: dict, ugvs: dict, violations: list) -> None:
    for u in uavs.values():
        for k, s in enumerate(u.steps):
            if not inst.has_task(s.point):
                violations.append(Violation(u.name, k, "unknown_task", f"no task point {s.point!r}"))
            elif s.action == RECHARGE and not inst.task(s.point).is_ground:
                violations.append(Violation(u.name, k, "recharge_point",
                                            f"recharge at {s.point!r}, which is not a ground point"))
            if s.action == RECHARGE and s.partner not in ugvs:
                violations.append(Violation(u.name, k, "unknown_agent", f"no UGV {s.partner!r} in the team"))
    for g in ugvs.values():
        for k, s in enumerate(g.steps):
            if not inst.has_task(s.point):
                violations.append(Violation(g.name, k, "unknown_task", f"no task point {s.point!r}"))
            elif not inst.task(s.point).is_ground:
                violations.append(Violation(g.name, k, "recharge_point",
                                            f"UGVs stop only at ground points; {s.point!r} is aerial"))
            if s.partner not in uavs:
                violations.append(Violation(g.name, k, "unknown_agent", f"no UAV {s.partner!r} in the team"))


def _check_pairing(uavs: dict, ugvs: dict, violations: list) -> None:
    """Each UAV's recharges on a UGV must be that UGV's recharges of the UAV, same points, same order."""
    _, problems = pair_recharges({n: u.steps for n, u in uavs.items()}, {n: g.steps for n, g in ugvs.items()})
    for kind, a, ka, b, *rest in problems:
        if kind == "mismatch":
            kb = rest[0]
            pu, pb = uavs[a].steps[ka].point, ugvs[b].steps[kb].point
            violations.append(Violation(a, ka, "recharge_mismatch", f"recharge at {pu} on {b}, but {b} step {kb} "
                                        f"recharges {a} at {pb}"))
        elif kind == "uav_unmatched":
            violations.append(Violation(a, ka, "recharge_unmatched", f"{b}'s list has no matching recharge of {a}"))
        else:
            violations.append(Violation(a, ka, "recharge_unmatched", f"{b}'s list has no matching recharge on {a}"))
