"""The searches' plan forms, and every conversion between them and `Plan`, in one place.

Sorties form (the shared currency of the searches): sorties {uav: [[tasks], landing, ugv]} (task
indices; every sortie ends with a recharge at `landing` on `ugv`) and orders {ugv: [(uav, sortie
index)]} (each UGV's recharges in order). polish.py searches it directly (PlanTimer times it).

Group form (improve.py's search and the bilevel heuristic's solution): per UGV group, "seqs" (its
stops in order), "routes" (per stop, each UAV's sorties ending there) and "required" (stops that
must keep a landing), plus "prelude" (recharges of UAVs airborne at a mid-mission start). It is
the sorties form of groups where every UAV recharges on one UGV, with each stop's recharges
timed first come, first served (GroupTimer, and `build` below, which replays it with PlanBuilder).

Conversions: Plan -> sorties (`read_plan`), sorties -> Plan (`write_plan`), sorties -> groups
(`groups_of`, `group_form`), groups -> Plan (`build`, then PlanBuilder.to_plan).
"""
from __future__ import annotations

from ..planners.plan_builder import PlanBuilder
from ..problem.instance import Instance
from ..simulation.plan import RECHARGE, VISIT, Plan, Step
from ..simulation.rules import pair_recharges


def read_plan(inst: Instance, plan: Plan):
    """(sorties {uav: [[tasks], landing, ugv]}, orders {ugv: [(uav, sortie)]}) or None if the
    plan has visits after a UAV's last recharge or recharge lists that do not match (paired as the
    simulator pairs them: rules.pair_recharges)."""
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
    return sorties, orders


def write_plan(inst: Instance, sorties: dict, orders: dict, planner: dict) -> Plan:
    ids = [t.id for t in inst.tasks]
    uavs = {u: [st for tasks, land, g in ss for st in [Step(VISIT, ids[k]) for k in tasks] + [Step(RECHARGE, ids[land], g)]]
            for u, ss in sorties.items()}
    ugvs = {g: [Step(RECHARGE, ids[sorties[u][j][1]], u) for u, j in order] for g, order in orders.items()}
    return Plan(inst.name, uavs, ugvs, None, dict(planner))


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


def group_form(inst: Instance, sorties: dict, order: list, uavs: list) -> dict:
    """improve.py's form of one UGV's group: its stops (consecutive recharges at one point are one
    stop), per stop each UAV's sorties ending there, and which stops must keep a landing."""
    seqs, routes = [], []
    for u, j in order:
        tasks, land, _ = sorties[u][j]
        if not seqs or seqs[-1] != land:
            seqs.append(land)
            routes.append([[] for _ in uavs])
        routes[-1][uavs.index(u)].append(list(tasks))
    flown = {t for rk in routes for r in rk for s in r for t in s}
    seen, required = {inst.index(inst.depot)}, []
    for p in seqs:  # the first landing at a point nothing else visits must stay
        required.append(p not in flown and p not in seen)
        seen.add(p)
    return {"seqs": seqs, "routes": routes, "required": required}


def prelude_builder(inst: Instance, sol) -> PlanBuilder:
    b = PlanBuilder(inst)
    for u, g, point in sol.get("prelude", []):
        b.recharge(u, g, point)
    return b


def build(inst: Instance, groups, sol) -> PlanBuilder:
    """Replay a solution (per UGV: stops in order, per stop the UAVs' sorties) with PlanBuilder."""
    b = prelude_builder(inst, sol)
    for g, uavs in groups.items():
        for s, routes_v in zip(sol["seqs"][g], sol["routes"][g]):
            apply_sorties(b, g, uavs, routes_v, s)
    finish(b, groups)
    return b


def finish(b: PlanBuilder, groups) -> bool:
    """UAVs still airborne (only from a mid-mission state) land at the nearest ground point on
    their UGV; True when every task is visited."""
    for g, uavs in groups.items():
        for u in uavs:
            if b.uavs[u].needs_landing:
                b.recharge(u, g, b.nearest_ground(b.uavs[u].pos))
    return b.all_visited()


def apply_sorties(b: PlanBuilder, ugv: str, uavs, routes_v, dest) -> None:
    """Add the sorties in landing order, so the UGV recharges UAVs first come, first served."""
    pending = {u: list(r) for u, r in zip(uavs, routes_v) if r}
    flight_s = b.rules.flight_s
    while pending:
        def landing(u):
            track = b.uavs[u]
            pos, t = track.pos, track.t
            for j in list(pending[u][0]) + [dest]:
                t += flight_s(b.fly[pos, j])
                pos = j
            return t
        u = min(pending, key=lambda name: (landing(name), name))
        sortie = pending[u].pop(0)
        for j in sortie:
            b.visit(u, j)
        b.recharge(u, ugv, dest)
        if not pending[u]:
            del pending[u]
