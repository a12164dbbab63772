"""The searches' one plan form, `SearchPlan`, and its conversion to and from `Plan` (here only).

A SearchPlan is a plan as the local searches see it:
- sorties {uav: [[tasks], landing, ugv]}: per UAV, what it flies between recharges (task indices),
  each sortie ending with a recharge at ground point `landing` on `ugv`;
- orders {ugv: [(uav, sortie index)]}: each UGV's recharges in the order it serves them;
- fixed {ugv: n}: the first n recharges of each UGV stay as they are (the landings of UAVs airborne
  at a mid-mission start, which the bilevel heuristic makes first); the searches start after them;
- stops, in a stop plan only (the group search's: one UGV's group after its fixed recharges):
  {ugv: [[point, required]]}, the UGV's refuel stops in order, each with whether it must keep a
  landing (its point is flown over by nothing else); each sortie names its stop by index in place
  of the UGV, and the orders are left empty (GroupTimer serves each stop first come, first served).

Both searches run on it with one engine and one set of moves (search/): polish.py on the plan
(PlanTimer times it), improve.py's group search (the bilevel heuristic's and polish's first
stage) on each UGV's group read as a stop plan and written back (GroupTimer times it and says in
which order each stop's recharges come); the split and pair searches hand their plans over as
SearchPlans, and the bilevel heuristic its PlanBuilder plan. `read_plan` (Plan -> SearchPlan) and
`write_plan` (SearchPlan -> Plan; `timed_plan` with the simulator's time) are the only conversions.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..planners.plan_builder import PlanBuilder
from ..problem.instance import Instance
from ..simulation.plan import RECHARGE, VISIT, Plan, Step
from ..problem.rules import pair_recharges
from ..simulation.simulator import simulate


@dataclass
class SearchPlan:
    sorties: dict  # uav -> [[tasks], landing, ugv (or, in a stop plan, the index of its stop)]
    orders: dict  # ugv -> [(uav, sortie index)]
    fixed: dict = field(default_factory=dict)  # ugv -> leading recharges the searches keep
    stops: dict = field(default_factory=dict)  # a stop plan's {ugv: [[point, must keep a landing]]}

    def copy(self) -> "SearchPlan":
        return SearchPlan({u: [[list(t), land, g] for t, land, g in ss] for u, ss in self.sorties.items()},
                          {g: list(o) for g, o in self.orders.items()}, dict(self.fixed), self._stops_copy())

    def edited(self, uavs=(), orders: bool = False) -> "SearchPlan":
        """A copy in which the sorties of `uavs`, the stops (and with `orders`, the recharge orders)
        may be changed in place; the rest is shared with this plan, which must then stay as it is."""
        sorties = dict(self.sorties)
        for u in uavs:
            sorties[u] = [[list(t), land, g] for t, land, g in sorties[u]]
        return SearchPlan(sorties, {g: list(o) for g, o in self.orders.items()} if orders else self.orders, self.fixed,
                          self._stops_copy())

    def _stops_copy(self) -> dict:
        return {g: [list(x) for x in st] for g, st in self.stops.items()} if self.stops else self.stops


def read_plan(inst: Instance, plan: Plan, fixed: dict | None = None) -> SearchPlan | None:
    """The plan as a SearchPlan, or None if it has visits after a UAV's last recharge or recharge
    lists that do not match (paired as the simulator pairs them: rules.pair_recharges)."""
    uav_routes = {u: plan.uavs.get(u, []) for u in inst.team.uavs}
    ugv_routes = {g: plan.ugvs.get(g, []) for g in inst.team.ugvs}
    sorties, sortie_of = {}, {}
    for u, steps in uav_routes.items():
        out, cur = [], []
        for k, s in enumerate(steps):
            if s.action == RECHARGE:
                if s.partner not in ugv_routes:
                    return None
                sortie_of[u, k] = len(out)
                out.append([cur, inst.index(s.point), s.partner])
                cur = []
            else:
                cur.append(inst.index(s.point))
        if cur:
            return None
        sorties[u] = out
    pairs, problems = pair_recharges(uav_routes, ugv_routes)
    if problems:
        return None
    by_ugv = {v: k for k, v in pairs.items()}
    orders = {}
    for g, steps in ugv_routes.items():
        orders[g] = []
        for kg in range(len(steps)):
            if (g, kg) not in by_ugv:
                return None
            u, ku = by_ugv[g, kg]
            orders[g].append((u, sortie_of[u, ku]))
    return SearchPlan(sorties, orders, {g: n for g, n in (fixed or {}).items() if n})


def write_plan(inst: Instance, form: SearchPlan, planner: dict) -> Plan:
    """The SearchPlan as a Plan (mission time unset: the simulator times it)."""
    ids = [t.id for t in inst.tasks]
    sorties = form.sorties
    def flown(tasks, land, g):
        return [Step(VISIT, ids[k]) for k in tasks] + [Step(RECHARGE, ids[land], g)]

    uavs = {u: [st for s in ss for st in flown(*s)] for u, ss in sorties.items()}
    ugvs = {g: [Step(RECHARGE, ids[sorties[u][j][1]], u) for u, j in order] for g, order in form.orders.items()}
    return Plan(inst.name, uavs, ugvs, None, dict(planner))


def timed_plan(inst: Instance, form: SearchPlan, planner: dict) -> Plan | None:
    """The SearchPlan as a Plan timed by the simulator, or None when the simulator refuses it."""
    return timed(inst, write_plan(inst, form, planner))


def timed(inst: Instance, plan: Plan) -> Plan | None:
    """`plan` with the simulator's mission time set (in place), or None when the simulator refuses it."""
    r = simulate(inst, plan)
    if not r.feasible:
        return None
    plan.mission_time_s = r.mission_time_s
    return plan


def groups_of(sorties: dict):
    """UGV -> UAVs recharging on it, or None when a UAV uses several UGVs."""
    groups = {}
    for u, ss in sorties.items():
        partners = {g for _, _, g in ss}
        if len(partners) > 1:
            return None
        if partners:
            groups.setdefault(partners.pop(), []).append(u)
    return groups


def start_builder(inst: Instance, form: SearchPlan) -> PlanBuilder:
    """A PlanBuilder that has flown the form's fixed recharges: where the searches start."""
    b = PlanBuilder(inst)
    for g, n in form.fixed.items():
        for u, j in form.orders[g][:n]:
            tasks, land, _ = form.sorties[u][j]
            for k in tasks:
                b.visit(u, k)
            b.recharge(u, g, land)
    return b
