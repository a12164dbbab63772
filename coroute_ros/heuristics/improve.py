"""The group search: a plan-level local search after the bilevel construction (our addition to the
paper), and the polish's first stage where every UAV recharges on one UGV.

The bilevel solution keeps its structure: per UGV the ordered refuel stops, per stop the sorties of
each UAV, every sortie ending with a recharge at that stop. `improve_groups` reads each UGV's group
from the searches' one form as a stop plan (plan_forms.SearchPlan.stops: consecutive recharges at
one point are one stop; which stops must keep a landing), searches it with the one engine
(search/engine.py) and GroupTimer (each stop's recharges first come, first served), and writes the
group back into the form in the order GroupTimer serves it. The moves (search/moves/, in this
order): drop an empty sortie, relocate a task (also within its sortie), give a sortie to another
UAV at its stop, shift a sortie to the neighbouring stop (UAVs may span subproblems), merge a
sortie into the UAV's next one, move a stop to another ground point. A move is kept when the
group's finish time drops (or stays and the flown distance drops). Groups never share agents, so
they are timed apart.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .plan_forms import SearchPlan, start_builder
from .search.engine import Search, iterate
from .search.group_timer import GroupTimer
from .search.moves.drop_empty import DropEmpty
from .search.moves.give_sortie import GiveSortie
from .search.moves.kick import Kick
from .search.moves.merge import Merge
from .search.moves.move_stop import MoveStop
from .search.moves.relocate import Relocate
from .search.moves.shift_stop import ShiftStop

__all__ = ["GroupTimer", "improve_groups", "improve_group", "stop_plan", "write_group", "MOVES"]

MOVES = (DropEmpty(), Relocate(sweep=False, same_sortie=True), GiveSortie(), ShiftStop(), Merge(), MoveStop())
KICK = Kick(task_first=True)


def improve_groups(inst, form: SearchPlan, groups: dict, deadline: float, rng: np.random.Generator,
                   rounds: int | None = None, critical_first: bool = False,
                   patience: int | None = None) -> SearchPlan:
    """improve_group on every UGV group {ugv: [uavs]} of `form` (every UAV recharging on its group's
    UGV only), each with an equal share of the time left, or (`critical_first`, the bilevel
    heuristic's choice) the group that finishes last first, with half as much again. Returns a new
    SearchPlan; a group the timer refuses from the start is left as it was."""
    start = start_builder(inst, form)
    seen = {inst.index(t) for t in inst.start_visited()}
    seen |= {form.sorties[u][j][1] for g, n in form.fixed.items() for u, j in form.orders[g][:n]}
    timers = {g: GroupTimer(inst, start, g, uavs) for g, uavs in groups.items()}
    parts = {g: stop_plan(form, g, uavs, seen) for g, uavs in groups.items()}
    order = list(groups)
    if critical_first:
        finish = {g: (timers[g].evaluate(parts[g]) or (math.inf,))[0] for g in groups}
        order = sorted(groups, key=lambda g: -finish[g])
    for i, g in enumerate(order):
        now = time.perf_counter()
        share = max(0.0, deadline - now) / (len(order) - i)
        if critical_first:
            slot = min(now + share * (1.5 if i == 0 and len(order) > 1 else 1.0), deadline)
        else:
            slot = now + share
        parts[g] = improve_group(timers[g], parts[g], slot, rng, rounds=rounds, patience=patience)
    out = form.copy()
    for g, uavs in groups.items():
        write_group(out, g, uavs, timers[g], parts[g])
    return out


def improve_group(timer: GroupTimer, plan: SearchPlan, deadline: float, rng: np.random.Generator,
                  rounds: int | None = None, patience: int | None = None) -> SearchPlan:
    """The iterated search (engine.iterate) on one group's stop plan: the best stop plan found
    (`plan` itself when the timer refuses it)."""
    search = Search(plan, timer, rng, deadline)
    if search.cur is None:
        return plan
    return iterate(search, MOVES, KICK, (), rounds, patience).plan


def stop_plan(form: SearchPlan, g, uavs, seen) -> SearchPlan:
    """One group's stop plan: its UAVs' sorties after the fixed ones, its stops in order
    (consecutive recharges at one point are one stop), each required when it is the first landing
    at a point nothing else flies over, nor was visited before (`seen`)."""
    stops, sorties = [], {u: [] for u in uavs}
    for u, j in form.orders[g][form.fixed.get(g, 0):]:
        tasks, land, _ = form.sorties[u][j]
        if not stops or stops[-1][0] != land:
            stops.append([land, False])
        sorties[u].append([list(tasks), land, len(stops) - 1])
    flown = {t for ss in sorties.values() for s in ss for t in s[0]}
    seen = set(seen)
    for stop in stops:
        stop[1] = stop[0] not in flown and stop[0] not in seen
        seen.add(stop[0])
    return SearchPlan(sorties, {}, {}, {g: stops})


def write_group(form: SearchPlan, g, uavs, timer: GroupTimer, plan: SearchPlan) -> None:
    """Put a group's stop plan back into `form` (in place): each UAV's sorties after its fixed
    ones, the UGV's recharges after its fixed ones in the order the timer serves them."""
    served = []
    if timer.evaluate(plan, served) is None:
        return
    prefix = form.orders[g][:form.fixed.get(g, 0)]
    count = {u: 0 for u in uavs}
    for u, j in prefix:
        count[u] = max(count[u], j + 1)
    for u in uavs:
        form.sorties[u] = form.sorties[u][:count[u]] + [[list(t), land, g] for t, land, _ in plan.sorties[u]]
    order = list(prefix)
    for u, _ in served:
        order.append((u, count[u]))
        count[u] += 1
    form.orders[g] = order
