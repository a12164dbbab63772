"""A local search after any planner: improve.py's moves on a finished plan.

It applies to plans in which every UAV recharges on one UGV only (always so with one UGV). The
plan is read back into improve.py's form: per UGV its stops in order (consecutive recharges at
one point are one stop) and per stop each UAV's sorties ending there. The moves (relocate a task
between sorties, drop a sortie left empty, hand a sortie to another UAV at the stop) keep the
UGV's stops, so the road side is unchanged. The result counts only if the simulator finds it
feasible and strictly faster.
"""
from __future__ import annotations

import time

import numpy as np

from ..planners.plan_builder import PlanBuilder
from ..problem.instance import Instance
from ..simulation.plan import RECHARGE, Plan
from ..simulation.simulator import simulate
from .improve import GroupTimer, improve_group


def _groups(plan: Plan):
    """UGV -> UAVs recharging on it, or None when a UAV uses several UGVs (or flies unrecharged)."""
    groups = {}
    for u, steps in plan.uavs.items():
        partners = {s.partner for s in steps if s.action == RECHARGE}
        if len(partners) > 1 or (steps and not partners):
            return None
        if partners:
            groups.setdefault(partners.pop(), []).append(u)
    return groups


def _sorties(inst: Instance, steps) -> list:
    """[(task indices flown, landing point index)] of one UAV's route."""
    out, cur = [], []
    for s in steps:
        if s.action == RECHARGE:
            out.append((cur, inst.index(s.point)))
            cur = []
        else:
            cur.append(inst.index(s.point))
    return out


def _group_solution(inst: Instance, plan: Plan, ugv: str, uavs: list):
    seqs, owners = [], []
    for s in plan.ugvs[ugv]:
        p = inst.index(s.point)
        if seqs and seqs[-1] == p:
            owners[-1].append(s.partner)
        else:
            seqs.append(p)
            owners.append([s.partner])
    sorties = {u: _sorties(inst, plan.uavs[u]) for u in uavs}
    taken = {u: 0 for u in uavs}
    routes = [[[] for _ in uavs] for _ in seqs]
    for k, who in enumerate(owners):
        for u in who:
            tasks, point = sorties[u][taken[u]]
            if point != seqs[k]:
                return None
            taken[u] += 1
            routes[k][uavs.index(u)].append(list(tasks))
    flown = {t for rk in routes for r in rk for s in r for t in s}
    seen, required = {inst.index(inst.depot)}, []
    for p in seqs:  # the first landing at a point nothing else visits must stay
        required.append(p not in flown and p not in seen)
        seen.add(p)
    return {"seqs": seqs, "routes": routes, "required": required}


def polish(inst: Instance, plan: Plan, deadline: float, seed: int = 0, rounds: int | None = None) -> Plan | None:
    """A strictly faster feasible plan found by `deadline` (perf_counter), or None. After the first
    descent it perturbs and descends again until the deadline, or `rounds` times."""
    from .bilevel import build  # the replay that turns stops and sorties into a plan

    if inst.state is not None or plan.mission_time_s is None:
        return None  # mid-mission starts may be airborne: improve.py's timer assumes they are not
    groups = _groups(plan)
    if not groups:
        return None
    parts = {}
    for g, uavs in groups.items():
        part = _group_solution(inst, plan, g, uavs)
        if part is None:
            return None
        parts[g] = part
    b0 = PlanBuilder(inst)
    rng = np.random.default_rng(seed)
    order = list(groups)
    for i, g in enumerate(order):
        now = time.perf_counter()
        slot = now + max(0.0, deadline - now) / (len(order) - i)
        improve_group(GroupTimer(inst, b0, g, groups[g]), parts[g], slot, rng, rounds=rounds)
    sol = {k: {g: parts[g][k] for g in groups} for k in ("seqs", "routes", "required")}
    sol["prelude"] = []
    b = build(inst, groups, sol)
    if not b.all_visited():
        return None
    new = b.to_plan(dict(plan.planner))
    if simulate(inst, new).feasible and new.mission_time_s < plan.mission_time_s - 1e-6:
        return new
    return None
