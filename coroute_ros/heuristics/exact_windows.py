"""Exact windows: a large-neighbourhood search that frees a window of the plan and re-solves it exactly.

A window is a run of consecutive recharges of one UGV with the sorties that end in them. Every UAV
whose sorties are in the window takes off full from where its last recharge before the window left
it, and the UGV starts where its recharge before the window ended: the label-setting search of
`exact` (exact/label_search.py) re-solves the window from that state, bounded by the UGV's time at
the window's end in the plan, with everything outside it kept. The new window is spliced in and kept
when the whole plan, re-timed by the simulator, ends sooner. Windows are tried where the plan waits
most (a UAV landed before its UGV came, or a UGV for its UAV), until the stage's deadline.

A UAV's sorties must be consecutive on the window's UGV (none on another UGV in between), so one UGV
is searched at a time and a window holds at most WINDOW_BITS open points (the search's tables hold
2^bits sets per pair of ground points).

Off by default in the pipeline (`--windows S` turns it on): measured against the same budget without
it (drl, 8 missions each, this 2-core machine), U45G15 2-2 with 4.5 s 168.51 min against 168.24 and
U15G5 2-1 with 1.5 s 188.68 against 185.14. The learned planner's plans after its searches are
already optimal on almost every window (one window in 8 missions shortened them); from
greedy-construct's plans, which wait long, windows shorten U15G5 2-1 missions by a fifth.
"""
from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass

from ..exact.label_search import Start, search
from ..exact.planner import sortie_flight_s
from ..exact.sorties import build_sortie_table
from ..problem.instance import Instance
from ..problem.rules import FIXED, pair_recharges
from ..simulation.plan import RECHARGE, Plan, recharge, visit
from ..simulation.simulator import simulate

WINDOW_BITS = 8  # open points a window frees, at most
WINDOW_MAX_UAVS = 2  # UAVs whose sorties a window holds, at most
WINDOW_SECONDS = 0.5  # a window's search, at most: one hard window does not take the stage's time


@dataclass(frozen=True)
class Window:
    ugv: str
    first: int  # the UGV's recharges first..last (indices into its route)
    last: int
    sorties: dict  # uav -> (first step, last step): the UAV's steps the window frees (its last one a recharge)
    waste_s: float  # waiting inside the window (UAVs for the UGV and the UGV for UAVs)
    points: frozenset  # the points visited only inside it: the search's open points


def applies(inst: Instance) -> bool:
    """Missions planned from their start with every recharge the same length (the search's model)."""
    return inst.state is None and inst.params.recharge_model == FIXED and bool(inst.team.ugvs)


def windows(inst: Instance, plan: Plan, timelines: dict) -> list:
    """Every window of the plan, the most waiting first."""
    u2g, _ = pair_recharges(plan.uavs, plan.ugvs)
    g2u = {side: k for k, side in u2g.items()}
    seen = Counter(s.point for steps in {**plan.uavs, **plan.ugvs}.values() for s in steps)
    seen.update({p: 1 for p in inst.start_visited()})  # never a bit
    out = []
    for g, steps in plan.ugvs.items():
        for first in range(len(steps)):
            for last in range(first, len(steps)):
                w = _window(plan, timelines, u2g, g2u, seen, g, first, last)
                if w is None:
                    break
                out.append(w)
    return sorted(out, key=lambda w: -w.waste_s)


def _window(plan, timelines, u2g, g2u, seen, g, first, last) -> Window | None:
    sorties = {}
    for k in range(first, last + 1):
        uav, ku = g2u[(g, k)]
        lo, _ = sorties.get(uav, (_sortie_start(plan.uavs[uav], ku), ku))
        sorties[uav] = (lo, ku)
    if len(sorties) > WINDOW_MAX_UAVS:
        return None
    inside = Counter(s.point for s in plan.ugvs[g][first:last + 1])
    for uav, (lo, hi) in sorties.items():
        for k in range(lo, hi + 1):  # consecutive on this UGV: no recharge on another in between
            s = plan.uavs[uav][k]
            if s.action == RECHARGE and (u2g[(uav, k)][0] != g or not first <= u2g[(uav, k)][1] <= last):
                return None
            inside[s.point] += 1
    points = frozenset(p for p, n in inside.items() if n >= seen[p])  # visited nowhere else
    if len(points) > WINDOW_BITS:
        return None
    waste = sum(timelines[g][k].start_s - timelines[g][k].arrive_s for k in range(first, last + 1))
    waste += sum(timelines[u][k].start_s - timelines[u][k].arrive_s for u, (_, hi) in sorties.items()
                 for k in range(sorties[u][0], hi + 1) if plan.uavs[u][k].action == RECHARGE)
    return Window(g, first, last, sorties, waste, points)


def _sortie_start(steps, k) -> int:
    """The first step of the sortie that ends with recharge `k`."""
    j = k
    while j > 0 and steps[j - 1].action != RECHARGE:
        j -= 1
    return j


@dataclass(frozen=True)
class WindowProblem:
    table: object  # exact/sorties.SortieTable: the window's points open, the rest visited
    start: Start
    goal: tuple  # (UGV points, UAV points) where the plan has them end the window
    end_s: float  # the UGV's time at the window's end in the plan
    uavs: list


def problem(inst: Instance, plan: Plan, timelines: dict, w: Window) -> WindowProblem:
    """Window `w` as the exact search's problem: the points visited only inside it are open, the
    vehicles start where the plan has them before it and must end where the plan has them after it."""
    uavs = list(w.sorties)
    table = build_sortie_table(inst, {t.id for t in inst.tasks} - w.points)
    ground = {int(t): i for i, t in enumerate(table.ground)}

    def at(point) -> int:
        return ground[inst.index(point)]

    def free(agent, steps, k):
        """Where and when `agent` is free before its step k: the depot at the start (applies: no state)."""
        return (at(inst.depot), 0.0) if k == 0 else (at(steps[k - 1].point), float(timelines[agent][k - 1].end_s))

    g_at, g_t = free(w.ugv, plan.ugvs[w.ugv], w.first)
    ups = [free(u, plan.uavs[u], w.sorties[u][0]) for u in uavs]
    start = Start((g_at,), tuple(p for p, _ in ups), (g_t,), tuple(t for _, t in ups))
    # each ends where the plan had it end, so the rest of the plan flies from the same points
    goal = ((at(plan.ugvs[w.ugv][w.last].point),), tuple(at(plan.uavs[u][w.sorties[u][1]].point) for u in uavs))
    return WindowProblem(table, start, goal, float(timelines[w.ugv][w.last].end_s), uavs)


def solve(inst: Instance, plan: Plan, timelines: dict, w: Window, time_limit_s: float) -> Plan | None:
    """`plan` with window `w` re-solved exactly, or None if the search finds nothing that frees the
    window's UGV sooner (or does not finish in `time_limit_s`)."""
    wp = problem(inst, plan, timelines, w)
    table, uavs = wp.table, wp.uavs
    found = search(inst, table, sortie_flight_s(inst, table), wp.end_s - 1e-3, time_limit_s, wp.start, wp.goal)
    if not found.finished or not found.events:
        return None
    new_u = {u: [] for u in uavs}
    new_g = []
    for x, _, take_off, landing, mask in found.events:
        point = inst.tasks[int(table.ground[landing])].id
        new_u[uavs[x]] += [visit(inst.tasks[j].id) for j in table.order(take_off, landing, mask)]
        new_u[uavs[x]].append(recharge(point, w.ugv))
        new_g.append(recharge(point, uavs[x]))
    routes = dict(plan.uavs)
    for u, (lo, hi) in w.sorties.items():
        routes[u] = plan.uavs[u][:lo] + new_u[u] + plan.uavs[u][hi + 1:]
    ugvs = dict(plan.ugvs)
    ugvs[w.ugv] = plan.ugvs[w.ugv][:w.first] + new_g + plan.ugvs[w.ugv][w.last + 1:]
    return Plan(plan.instance, routes, ugvs)


def improve(inst: Instance, plan: Plan, deadline: float, info: dict | None = None) -> Plan | None:
    """Windows re-solved exactly, the most waiting first, until `deadline` (perf_counter): the shorter
    plan, or None if no window ended the mission sooner."""
    best, res = None, simulate(inst, plan)
    current, tried = plan, set()
    while time.perf_counter() < deadline:
        todo = [w for w in windows(inst, current, res.timelines) if _key(current, w) not in tried]
        if not todo:
            break
        w = todo[0]
        tried.add(_key(current, w))
        trial = solve(inst, current, res.timelines, w, min(WINDOW_SECONDS, deadline - time.perf_counter()))
        if trial is None:
            continue
        r = simulate(inst, trial)
        if r.feasible and r.mission_time_s < res.mission_time_s - 1e-6:
            trial.mission_time_s = r.mission_time_s
            current, best, res = trial, trial, r
            if info is not None:
                info["windows_solved"] = info.get("windows_solved", 0) + 1
    return best


def _key(plan: Plan, w: Window) -> tuple:
    """A window by what it frees (the same steps in a changed plan are the same window)."""
    return (w.ugv, tuple(plan.ugvs[w.ugv][w.first:w.last + 1]),
            tuple((u, tuple(plan.uavs[u][lo:hi + 1])) for u, (lo, hi) in sorted(w.sorties.items())))
