"""Pair search for a team of as many UAVs as UGVs, from the mission's start: each UAV keeps one
UGV (a pair), so each pair is the one-UAV-one-UGV problem that split.py solves for a visiting
order, and what is left to search is which tasks each pair flies.

Why: at U45G15 2-2 the best plans found (DRL(10240) with 20 s of polish) mostly pair each UAV with
one UGV, while sampled plans often swap partners mid-mission; the sortie-level polish does not
untangle that, and the order-and-split search does not apply to two UAVs (`git show 5eb694b^:docs/RESULTS.md`).

1. orders: each UAV's first visits in the given plan, in its order (a task two UAVs reach goes to
   the first); UAV k is paired with UGV k (all start at the depot, so the pairing is free);
2. cross moves: a task of the pair that finishes last goes to another pair's order, at one of its
   INSERT_PLACES cheapest places by the flight detour; every candidate is timed by the split's
   dynamic program (batched, `split_many`), and the move that ends the mission earliest is made,
   until none ends it earlier;
3. each pair's order-and-split search (`split.resplit`), the last to finish first, in the time left.
The result is checked by the simulator. It is a different plan, not always a shorter one: the
caller polishes it and keeps the better (learning/planner.py).
"""
from __future__ import annotations

import time

import numpy as np

from ..problem.instance import Instance, MissionState, Team
from ..simulation.plan import Plan
from .plan_forms import SearchPlan, timed, write_plan
from .split import OneTeamSplitter, resplit, uav_orders

INSERT_PLACES = 3  # insertion places tried per moved task (the cheapest by flight detour)


def applies(inst: Instance) -> bool:
    """At least two UAVs, as many UGVs, none lost, planned from the mission's start."""
    return (len(inst.team.uavs) >= 2 and len(inst.team.uavs) == len(inst.team.ugvs) and not inst.team.failed
            and inst.state is None)


def pairs_of(inst: Instance) -> list:
    return list(zip(inst.team.uavs, inst.team.ugvs))


def pair_instance(inst: Instance, uav: str, ugv: str, own: set) -> Instance:
    """The one pair's problem: its UAV and UGV from the depot, every task but `own` (ids) done."""
    done = frozenset(t.id for t in inst.tasks if t.id not in own and t.id != inst.depot)
    state = MissionState(0.0, done, {uav: inst.uav_start(uav)}, {ugv: inst.ugv_start(ugv)})
    return inst.with_state(state, team=Team((uav,), (ugv,)))


def _detours(fly: np.ndarray, order: list, task: int) -> np.ndarray:
    """[len(order) + 1] metres added by flying `task` at each place of `order` (before its first, ...,
    after its last); the open ends add the one leg."""
    if not order:
        return np.zeros(1)
    o = np.asarray(order)
    out = np.empty(len(order) + 1)
    out[0] = fly[task, o[0]]
    out[-1] = fly[o[-1], task]
    out[1:-1] = fly[o[:-1], task] + fly[task, o[1:]] - fly[o[:-1], o[1:]]
    return out


def _cross_moves(splitters: dict, orders: dict, fly: np.ndarray, deadline: float) -> dict:
    """Move tasks out of the last-finishing pair while that ends the mission earlier; uav -> end."""
    end = {u: sp.split(orders[u])[0] for (u, _), sp in splitters.items()}
    ugv_of = {u: g for u, g in splitters}
    while time.perf_counter() < deadline:
        last = max(end, key=end.get)
        out_of = orders[last]
        if not out_of:
            break
        without = np.array([out_of[:p] + out_of[p + 1:] for p in range(len(out_of))], dtype=np.int64)
        end_without = splitters[last, ugv_of[last]].split_many(without)
        best = None  # (mission end, to, position taken, place given, end of `last`, end of `to`)
        for to in orders:
            if to == last:
                continue
            rest = max([e for u, e in end.items() if u not in (last, to)], default=0.0)
            into = orders[to]
            cands, where = [], []
            for p, task in enumerate(out_of):
                for q in np.argsort(_detours(fly, into, task), kind="stable")[:INSERT_PLACES]:
                    cands.append(into[:q] + [task] + into[q:])
                    where.append((p, int(q)))
            end_with = splitters[to, ugv_of[to]].split_many(np.array(cands, dtype=np.int64))
            for c, (p, q) in enumerate(where):
                value = max(end_without[p], end_with[c], rest)
                if best is None or value < best[0]:
                    best = (value, to, p, q, float(end_without[p]), float(end_with[c]))
        if best is None or best[0] >= max(end.values()) - 1e-6:
            break
        _, to, p, q, end_last, end_to = best
        task = out_of[p]
        orders[last] = out_of[:p] + out_of[p + 1:]
        orders[to] = orders[to][:q] + [task] + orders[to][q:]
        end[last], end[to] = end_last, end_to
    return end


def pair_plan(inst: Instance, plan: Plan, deadline: float, seed: int = 0,
              patience: tuple | None = None) -> Plan | None:
    """The pair search's plan from `plan` (feasible, checked by the simulator), or None where it
    does not apply or builds nothing feasible. Not always shorter than `plan`. `patience` =
    (least, per task): each pair's order-and-split search stops after max(least, per task x its
    tasks) kicks in a row without a new best (None: resplit's own)."""
    if not applies(inst):
        return None
    splitters = {(u, g): OneTeamSplitter(inst.with_state(None, team=Team((u,), (g,)))) for u, g in pairs_of(inst)}
    orders = uav_orders(inst, plan)
    end = _cross_moves(splitters, orders, inst.flight_distances, deadline)
    sorties, recharges = {}, {}
    for (u, g), sp in splitters.items():
        _, found = sp.split(orders[u])
        if found is None:
            return None
        form = sp.to_form(found)
        sorties.update(form.sorties)
        recharges.update(form.orders)
    out = write_plan(inst, SearchPlan(sorties, recharges), dict(plan.planner or {}))
    # each pair's order-and-split search, the last to finish first; each takes its share of the time left
    ranked = sorted(pairs_of(inst), key=lambda ug: -end[ug[0]])
    for k, (u, g) in enumerate(ranked):
        left = deadline - time.perf_counter()
        if left <= 0:
            break
        own = {inst.tasks[i].id for i in orders[u]}
        sub = pair_instance(inst, u, g, own)
        stop = {} if patience is None else {"patience": max(patience[0], patience[1] * len(own))}
        better = resplit(sub, Plan(out.instance, {u: out.uavs[u]}, {g: out.ugvs[g]}),
                         time.perf_counter() + left / (len(ranked) - k), seed, **stop)
        if better is not None:
            out.uavs[u], out.ugvs[g] = better.uavs[u], better.ugvs[g]
    return timed(inst, out)
