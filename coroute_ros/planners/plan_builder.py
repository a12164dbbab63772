"""Incremental plan construction under the simulator's timing rules (problem/rules.py).

Planners append visits and recharges here; the builder keeps each agent's clock, position and
battery exactly as `simulate` would recompute them (one leg at a time, through the sortie algebra
of simulation/segment.py: the same rules, in the same order), so a plan it emits needs no second
pass to know its mission time (tests still check every plan with the simulator).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem.instance import Instance
from ..simulation.plan import Plan, recharge, visit
from ..simulation.segment import SortieClock


@dataclass
class UavTrack:
    pos: int
    t: float
    battery: float
    needs_landing: bool  # airborne (or partly drained) at the start: must end on a UGV


@dataclass
class UgvTrack:
    node: int
    t: float  # free from (end of its last recharge)


class PlanBuilder:
    def __init__(self, inst: Instance):
        self.inst = inst
        self.clock = SortieClock(inst)  # each leg's time and battery, each recharge's end
        self.rules = rules = self.clock.rules
        self.energy_per_m = rules.energy_per_m
        self.fly = inst.flight_distances
        self.road = inst.roads.distances
        self.visited = np.zeros(len(inst.tasks), dtype=bool)
        for tid in inst.start_visited():
            self.visited[inst.index(tid)] = True
        self.uavs, self.ugvs = {}, {}
        for name in inst.team.uavs:
            s = inst.uav_start(name)
            pos = inst.index(s.at)
            airborne = rules.must_land_at_start(bool(inst.is_ground[pos]), s.battery_j)
            self.uavs[name] = UavTrack(pos, s.ready_s, s.battery_j, airborne)
        for name in inst.team.ugvs:
            s = inst.ugv_start(name)
            self.ugvs[name] = UgvTrack(s.at_node, s.ready_s)
        self.uav_steps = {n: [] for n in inst.team.uavs}
        self.ugv_steps = {n: [] for n in inst.team.ugvs}
        g = inst.ground_indices
        # nearest ground point to every task and the energy to get there
        self._nearest_ground = g[np.argmin(self.fly[:, g], axis=1)]
        self.energy_home = self.fly[np.arange(len(inst.tasks)), self._nearest_ground] * self.energy_per_m

    # ---- queries ----------------------------------------------------------------------------
    def energy(self, i: int, j: int) -> float:
        return float(self.fly[i, j] * self.energy_per_m)

    def nearest_ground(self, i: int) -> int:
        return int(self._nearest_ground[i])

    def can_visit(self, uav: str, j: int) -> bool:
        """Reach j and still reach some ground point afterwards."""
        u = self.uavs[uav]
        return self.rules.battery_ok(u.battery - self.energy(u.pos, j) - self.energy_home[j])

    def ugv_arrival(self, ugv: str, point: int) -> float:
        g = self.ugvs[ugv]
        return g.t + self.rules.drive_s(self.road[g.node, self.inst.tasks[point].road_node])

    def all_visited(self) -> bool:
        return bool(self.visited.all())

    # ---- actions ----------------------------------------------------------------------------
    def visit(self, uav: str, j: int) -> None:
        u = self.uavs[uav]
        u.t, u.battery = self.clock.landing(u.t, u.battery, self.fly[u.pos, j])
        u.pos = j
        u.needs_landing = True
        self.visited[j] = True
        self.uav_steps[uav].append(visit(self.inst.tasks[j].id))

    def land(self, uav: str, point: int) -> float:
        """Fly to ground point `point`; returns the landing time (battery is drawn now)."""
        u = self.uavs[uav]
        u.t, u.battery = self.clock.landing(u.t, u.battery, self.fly[u.pos, point])
        u.pos = point
        return u.t

    def recharge(self, uav: str, ugv: str, point: int) -> float:
        """Land `uav` at ground `point` (if not there yet) and recharge it on `ugv`; returns the end."""
        self.land(uav, point)  # a zero-length leg when already there, as the simulator flies it
        u, g = self.uavs[uav], self.ugvs[ugv]
        end = self.clock.recharge_end(u.t, self.ugv_arrival(ugv, point), u.battery)
        g.node, g.t = self.inst.tasks[point].road_node, end
        u.t, u.battery, u.needs_landing = end, self.rules.full_j, False
        self.visited[point] = True
        pid = self.inst.tasks[point].id
        self.uav_steps[uav].append(recharge(pid, ugv))
        self.ugv_steps[ugv].append(recharge(pid, uav))
        return end

    def mission_time(self) -> float:
        times = [self.inst.start_time()] + [u.t for u in self.uavs.values()] + [g.t for g in self.ugvs.values()]
        return float(max(times))

    def to_plan(self, planner: dict) -> Plan:
        return Plan(self.inst.name, {k: list(v) for k, v in self.uav_steps.items()},
                    {k: list(v) for k, v in self.ugv_steps.items()}, self.mission_time(), dict(planner))
