"""The constructive floor: nearest feasible task, land at the nearest ground point, the UGV that
can be there first comes to recharge. Always feasible on reachable instances; later planners must
beat it by far, and they fall back on it when they find nothing feasible."""
from __future__ import annotations

import time

import numpy as np

from ..problem.instance import Instance
from ..simulation.plan import Plan
from .plan_builder import PlanBuilder


def fly_sortie(b: PlanBuilder, uav: str, rng: np.random.Generator | None = None, noise: float = 0.0) -> int:
    """Visit nearest feasible unvisited tasks until none fits the battery; returns visits made.

    With `rng` and `noise` > 0 the distances are perturbed (a randomised nearest neighbour).
    """
    made = 0
    while True:
        u = b.uavs[uav]
        open_ = np.flatnonzero(~b.visited)
        if len(open_) == 0:
            return made
        ok = open_[[b.can_visit(uav, j) for j in open_]]
        if len(ok) == 0:
            return made
        d = b.fly[u.pos, ok]
        if rng is not None and noise > 0:
            d = d * (1.0 + noise * rng.random(len(ok)))
        b.visit(uav, int(ok[np.argmin(d)]))
        made += 1


def relocation_point(b: PlanBuilder, uav: str) -> int:
    """A ground point to fly to when no open task is reachable from here: the reachable ground point
    nearest the nearest open task (a UAV always can reach some ground point from a ground point)."""
    u = b.uavs[uav]
    open_ = np.flatnonzero(~b.visited)
    target = open_[np.argmin(b.fly[u.pos, open_])]
    ground = b.inst.ground_indices
    reachable = ground[b.rules.battery_ok_array(u.battery - b.fly[u.pos, ground] * b.energy_per_m)]
    reachable = reachable[reachable != u.pos] if len(reachable) > 1 else reachable
    return int(reachable[np.argmin(b.fly[reachable, target])])


def choose_ugv(b: PlanBuilder, point: int, landing_t: float) -> str:
    """The UGV that can start the recharge first (ties: the least busy)."""
    return min(b.ugvs, key=lambda g: (b.rules.recharge_start(landing_t, b.ugv_arrival(g, point)), b.ugvs[g].t))


def construct(inst: Instance, rng: np.random.Generator | None = None, noise: float = 0.0) -> PlanBuilder:
    b = PlanBuilder(inst)
    guard = 10 * (len(inst.tasks) + 1) * len(inst.team.uavs) + 100
    while guard > 0:
        guard -= 1
        pending = [n for n, u in b.uavs.items() if u.needs_landing]
        if b.all_visited() and not pending:
            break
        # the UAV with the smallest clock flies its next sortie (the paper's agent selection)
        candidates = list(b.uavs) if not b.all_visited() else pending
        uav = min(candidates, key=lambda n: (b.uavs[n].t, n))
        made = fly_sortie(b, uav, rng, noise)
        u = b.uavs[uav]
        if made == 0 and not u.needs_landing:
            point = relocation_point(b, uav)
        else:
            point = b.nearest_ground(u.pos)
        landing_t = u.t + b.rules.flight_s(b.fly[u.pos, point])
        b.recharge(uav, choose_ugv(b, point, landing_t), point)
    else:
        raise RuntimeError("greedy construction did not finish (no progress)")
    return b


def plan_greedy_construct(inst: Instance, **_) -> Plan:
    t0 = time.perf_counter()
    plan = construct(inst).to_plan({"method": "greedy-construct"})
    plan.planner["seconds"] = round(time.perf_counter() - t0, 4)
    return plan
