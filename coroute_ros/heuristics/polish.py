"""A local search after any planner: shorter missions from a finished, feasible plan.

The plan is read as the searches' one form (plan_forms.SearchPlan) and searched by the one engine
(search/engine.py) with PlanTimer (a fast path of the simulator with each UGV's recharge order
fixed). The moves (search/moves/, in this order) keep the pairing of recharges and change what is
flown: merge a sortie into the UAV's next one, relocate a task, land at another ground point,
swap two consecutive recharges of a UGV, hand a recharge to another UGV, let two recharges on two
UGVs trade UGVs, swap two nearby tasks of different sorties, move two consecutive tasks together;
2-opt tidies every sortie first and after each improvement. First-improvement descent on
(mission time, metres flown); optional perturbation rounds, each perturbation either a few
random relocations or a ruin and recreate of a task's neighbourhood. Before it, where every UAV recharges
on one UGV, improve.py's group search (the bilevel heuristic's) runs first: measured on DRL plans
of U45G15 1-1, it finds more there (369.3 -> 358 min against 364). The result counts only if the
simulator finds it feasible and strictly faster.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.simulator import simulate
from .improve import improve_groups
from .plan_forms import groups_of, read_plan, timed_plan
from .search.engine import Search, iterate
from .search.moves.exchange import Exchange
from .search.moves.kick import Kick
from .search.moves.merge import Merge
from .search.moves.move_landing import MoveLanding
from .search.moves.move_pair import MovePair
from .search.moves.reassign import Reassign
from .search.moves.relocate import Relocate
from .search.moves.reorder import Reorder
from .search.moves.ruin_recreate import RuinRecreate
from .search.moves.swap_ugvs import SwapUgvs
from .search.moves.two_opt import TwoOpt
from .search.plan_timer import PlanTimer

__all__ = ["polish", "sortie_search", "MOVES", "TIDY"]

MOVES = (Merge(), Relocate(), MoveLanding(), Reorder(), Reassign(), SwapUgvs(), Exchange(), MovePair())
TIDY = (TwoOpt(),)
RELOCATIONS, RUIN = Kick(), RuinRecreate()


def kick(search, moves: int) -> bool:
    """The iterated search's perturbation: random relocations or a ruin and recreate, one or the
    other at even odds; a lone UAV's relocations only (measured at 1-1, where the order-and-split
    search re-cuts the plan after the polish: the ruin made one U45G15 mission in 20 worse by 3.7 %). Either
    alone leaves some missions worse than the other finds them (docs/PLANNERS.md, what a longer
    budget buys)."""
    if len(search.plan.sorties) > 1 and search.rng.random() < 0.5:
        return RUIN(search, moves)
    return RELOCATIONS(search, moves)


def sortie_search(inst: Instance, form, rng, deadline: float = float("inf")) -> Search:
    """The search over sorties on `form` (its `cur` is None when PlanTimer refuses the form)."""
    always = {inst.index(inst.depot)} | (
        {inst.index(v) for v in inst.state.visited} | {inst.index(s.at) for s in inst.state.uavs.values()}
        if inst.state is not None else set())
    return Search(form, PlanTimer(inst), rng, deadline, always)


def polish(inst: Instance, plan: Plan, deadline: float, seed: int = 0, rounds: int | None = None,
           patience: int | None = None) -> Plan | None:
    """A strictly faster feasible plan found by `deadline` (perf_counter), or None (also when `plan`
    itself is infeasible: the simulator times the starting point). Each stage descends, then
    perturbs and descends again until its deadline, or `rounds` times: first improve.py's group
    search where it applies (half the time), then the search over sorties. With `patience`, a stage
    also stops after that many perturbations in a row without a better plan (a converged search
    need not use all of its time)."""
    start = simulate(inst, plan)
    if not start.feasible:
        return None
    plan = dataclasses.replace(plan, mission_time_s=start.mission_time_s)
    now = time.perf_counter()
    grouped = _polish_by_groups(inst, plan, now + 0.5 * max(0.0, deadline - now), seed, rounds, patience)
    last = _polish_sorties(inst, grouped or plan, deadline, seed, rounds, patience)
    return last or grouped


def _faster(inst: Instance, form, plan: Plan) -> Plan | None:
    """`form` as a plan if the simulator finds it feasible and strictly faster than `plan`."""
    new = timed_plan(inst, form, plan.planner)
    return new if new is not None and new.mission_time_s < plan.mission_time_s - 1e-6 else None


def _polish_sorties(inst: Instance, plan: Plan, deadline: float, seed: int, rounds, patience=None) -> Plan | None:
    form = read_plan(inst, plan)
    if form is None:
        return None
    search = sortie_search(inst, form, np.random.default_rng(seed), deadline)
    if search.cur is None:
        return None
    best = iterate(search, MOVES, kick, TIDY, rounds, patience)
    return _faster(inst, best.plan, plan)


def _polish_by_groups(inst: Instance, plan: Plan, deadline: float, seed: int, rounds, patience=None) -> Plan | None:
    """improve.py's search (the bilevel heuristic's) when every UAV recharges on one UGV: it also
    re-times each stop's recharges first come, first served and shifts sorties between stops."""
    if inst.state is not None:
        return None  # mid-mission starts may be airborne: improve.py's timer assumes they are not
    form = read_plan(inst, plan)
    groups = None if form is None else groups_of(form.sorties)
    if not groups:
        return None
    form = improve_groups(inst, form, groups, deadline, np.random.default_rng(seed), rounds=rounds, patience=patience)
    return _faster(inst, form, plan)
