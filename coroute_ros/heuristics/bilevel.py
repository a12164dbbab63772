"""The paper's bilevel heuristic ("UGV first, UAV second", section 3 and appendix), as a planner.

Outer level: a minimum set cover (CP-SAT) picks refuel stops among the ground points so every task
lies within half the flight range of a stop, the depot included; OR-Tools routing orders the stops
for the UGV (a TSP from the depot; several UGVs split the stops, see tsp.route_ugvs); each task
goes to its nearest stop, giving one subproblem per stop (source stop -> destination stop).
Inner level: per subproblem an E-VRPTW for the UAVs riding with that UGV (evrptw.solve_evrptw),
under guided local search, tabu search or simulated annealing. The plan is then assembled with
PlanBuilder, which applies the simulator's rules (UGV waits for UAVs, UAVs wait for the UGV, one
UAV recharged at a time), and the plan-level local search (improve.py) works on it as the
searches' one form (plan_forms.SearchPlan); `plan_bilevel` runs it under the planner contract (planners/contract.py:
the simulator judges, and if anything fails the greedy constructive plan is returned instead, with
planner["fallback"] saying why).

What differs from the paper (see docs/PLANNERS.md):
- the UGV's route is an open path (the mission ends at the last recharge, no return to the depot);
- a UAV with nothing to do in a subproblem stays on the ground where it is (battery full) instead
  of following the UGV and queueing for a pointless recharge, so UAVs can span subproblems;
- the inner objective is the subproblem makespan, and the one-UAV-at-a-time recharge at the
  destination is a constraint of the VRP, not only an after-the-fact correction;
- several UGVs split the stops by a min-max VRP (each with its own UAVs) and work in parallel;
- the outer level tries a few covers (minimum size and one or two stops more) and both the
  time budget and the winner are chosen by simulated mission time.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..problem.rules import rules_of
from ..planners.defaults import BILEVEL_TIME_LIMIT_S
from ..planners.plan_builder import PlanBuilder
from .evrptw import VehicleStart, solve_evrptw
from .improve import improve_groups
from .plan_forms import read_plan, timed_plan
from .set_cover import CoverError, assign_to_stops, min_set_cover
from .tsp import _metaheuristic, route_ugvs

METAHEURISTICS = ("gls", "ts", "sa")
DEFAULT_TIME_LIMIT_S = BILEVEL_TIME_LIMIT_S
VRP_SHARE = 0.4  # of the time limit for the inner VRPs; the rest for the plan-level local search
COVER_MARGIN_M = 0.5  # coverage radius = half range minus this (integer rounding in the VRP)


def plan_bilevel(inst: Instance, metaheuristic: str = "gls", time_limit: float | None = None, **options) -> Plan:
    """A feasible plan by the bilevel heuristic within about `time_limit` seconds (default 10),
    under the planner contract (planners/contract.py: greedy-construct's plan, with the reason in
    planner["fallback"], when the heuristic has none)."""
    from ..planners.contract import checked

    info = options.pop("planner", None) or {}
    return checked(inst, lambda: propose_bilevel(inst, metaheuristic, time_limit, planner=info, **options), info)


def propose_bilevel(inst: Instance, metaheuristic: str = "gls", time_limit: float | None = None,
                    extra_stops: int | None = None, improve: bool = True, seed: int = 0,
                    planner: dict | None = None, **_) -> Plan:
    """The bilevel heuristic's proposal; raises NoPlan when it finds none. `planner` receives the
    planner info as it is known (kept by the contract on a fallback)."""
    from ..planners.contract import NoPlan

    _metaheuristic(metaheuristic)  # bad names are input errors, raised before any work
    t0 = time.perf_counter()
    limit = BILEVEL_TIME_LIMIT_S if time_limit is None else float(time_limit)
    if not math.isfinite(limit) or limit <= 0:
        from ..problem.errors import InputError
        raise InputError("time_limit", f"must be a positive number of seconds, got {time_limit}")
    info = {} if planner is None else planner
    info.clear()
    info.update({"method": f"bilevel-{metaheuristic}", "metaheuristic": metaheuristic, "time_limit_s": limit})
    try:
        best = _best_of_covers(inst, metaheuristic, limit, t0, extra_stops, dict(info), improve, seed)
    except CoverError as e:
        raise NoPlan(f"set cover: {e}") from e
    if best is None:
        raise NoPlan("no feasible bilevel plan")
    return best


def _best_of_covers(inst, metaheuristic, limit, t0, extra_stops, info, improve=True, seed=0):
    """Outer-level variants (cover size k_min, k_min+1, ...): each gets a share of the time."""
    b0 = PlanBuilder(inst)
    open_tasks = np.flatnonzero(~b0.visited)
    if len(open_tasks) == 0 and not any(u.needs_landing for u in b0.uavs.values()):
        return b0.to_plan(dict(info))
    dist = inst.flight_distances
    radius = cover_radius_m(inst)
    ground = inst.ground_indices
    forced = [inst.index(inst.depot)] if inst.state is None else []
    cover_tasks = np.array(sorted(set(open_tasks.tolist())), dtype=int)
    base = min_set_cover(dist, cover_tasks, ground, radius, forced=forced, time_limit=min(2.0, limit / 4))
    if extra_stops is None:
        extra_stops = 1 if len(cover_tasks) >= 10 else 0
    variants = [base]
    for extra in range(1, extra_stops + 1):
        if len(base) + extra > len(ground):
            break
        alt = min_set_cover(dist, cover_tasks, ground, radius, forced=forced, exactly=len(base) + extra,
                            time_limit=min(1.0, limit / 8))
        if alt:
            variants.append(alt)
    groups = _groups(inst)
    vrp_budget = limit * (VRP_SHARE if improve else 1.0)
    best, best_t, tried = None, math.inf, []
    for k, stops in enumerate(variants):
        remaining = vrp_budget - (time.perf_counter() - t0)
        share = remaining / (len(variants) - k)
        if share <= 0.05 and best is not None:
            break
        got = _solve_once(inst, stops, radius, metaheuristic, max(share, 0.05), dict(info))
        if got is None:
            continue
        b, fixed, sinfo = got
        t_end = b.mission_time()
        tried.append({"stops": len(stops), "mission_time_s": round(t_end, 1)})
        if t_end < best_t:
            best, best_t = (b.to_plan(sinfo), fixed), t_end
    if best is None:
        return None
    plan, fixed = best
    plan.planner["variants"] = tried
    if improve:
        plan = _improve(inst, groups, plan, fixed, t0 + limit, seed)
    return plan  # the planner contract judges it


def cover_radius_m(inst: Instance) -> float:
    """The set cover's radius: the kernel's task radius, less the VRP's rounding margin."""
    return rules_of(inst).task_radius_m - COVER_MARGIN_M


def _improve(inst, groups, plan, fixed, deadline, seed):
    """Plan-level local search (improve.py) on every UGV group, critical group first, after the
    landings of UAVs airborne at the start (`fixed`: per UGV, how many of its first recharges)."""
    form = read_plan(inst, plan, fixed)
    if form is None:
        return plan
    form = improve_groups(inst, form, groups, deadline, np.random.default_rng(seed), critical_first=True)
    new = timed_plan(inst, form, plan.planner)
    if new is not None and new.mission_time_s <= plan.mission_time_s + 1e-6:
        new.planner["improved_from_s"] = round(plan.mission_time_s, 1)
        return new
    return plan


def _groups(inst: Instance):
    """UAVs split round-robin over the UGVs that get any (at most one UGV per UAV)."""
    ugvs = list(inst.team.ugvs)[:len(inst.team.uavs)]
    groups = {g: [] for g in ugvs}
    for i, u in enumerate(inst.team.uavs):
        groups[ugvs[i % len(ugvs)]].append(u)
    return groups


def _work_estimate(inst, stop, tasks) -> float:
    """Seconds of UAV work a stop's subproblem needs: star flights plus the recharges they imply."""
    if not tasks:
        return 0.0
    rules = rules_of(inst)
    star = 2.0 * inst.flight_distances[stop, tasks].sum()
    sorties = max(1.0, math.ceil(star / rules.usable_range_m))
    return rules.flight_s(star) * 0.6 + sorties * rules.longest_recharge_s


def _solve_once(inst, stops, radius, metaheuristic, budget, info):
    t_start = time.perf_counter()
    b = PlanBuilder(inst)
    dist = inst.flight_distances
    open_tasks = np.flatnonzero(~b.visited)
    assigned = assign_to_stops(dist, open_tasks, stops, radius)
    groups = _groups(inst)
    ugv_names = list(groups)
    # stop list for the UGV routing; each stop is a road node, the depot included as a stop
    stop_list = list(stops)
    work = [_work_estimate(inst, s, [t for t in assigned[s] if t != s]) for s in stop_list]
    road = inst.roads.distances
    prelude = _land_airborne(b, groups)
    starts = [b.ugvs[g].node for g in ugv_names]
    routes = route_ugvs(road, starts, [inst.tasks[s].road_node for s in stop_list], work,
                        [len(groups[g]) for g in ugv_names], inst.params.ugv_speed,
                        time_limit=min(1.0, budget * 0.1), metaheuristic=metaheuristic)
    seqs = {g: [stop_list[k] for k in r] for g, r in zip(ugv_names, routes)}
    # time for the inner level, shared by subproblem size
    sizes = {g: [len(assigned[s]) + 1 for s in seqs[g]] for g in ugv_names}
    total = sum(sum(v) for v in sizes.values()) or 1
    inner = max(0.05, budget - (time.perf_counter() - t_start))
    rules = b.rules
    fallbacks = 0
    stops_made = 0
    for g in ugv_names:
        uavs = groups[g]
        for k, s in enumerate(seqs[g]):
            tasks = [t for t in assigned[s] if not b.visited[t] and t != s]
            require_dest = not b.visited[s]
            if not tasks and not require_dest:
                continue
            tl = inner * sizes[g][k] / total
            t_r = b.ugv_arrival(g, s)
            vehicles = [VehicleStart(b.uavs[u].pos, b.uavs[u].t,
                                     (rules.full_j - b.uavs[u].battery) / b.energy_per_m,
                                     b.uavs[u].needs_landing) for u in uavs]
            # the VRP plans with the longest recharge (exact under the fixed model, an upper bound
            # under the linear one); PlanBuilder then times the sorties by the rules
            routes_v = solve_evrptw(dist, tasks, s, t_r, vehicles, rules.usable_range_m, rules.uav_speed,
                                    rules.longest_recharge_s, metaheuristic, tl, require_dest=require_dest)
            if routes_v is None or not _energy_ok(b, uavs, routes_v, s):
                fallbacks += 1
                routes_v = _star_sorties(b, uavs, tasks, s)
            apply_sorties(b, g, uavs, routes_v, s)
            stops_made += 1
    if not finish(b, groups):
        return None
    info.update({"stops": [inst.tasks[s].id for s in stops],
                 "ugv_routes": {g: [inst.tasks[s].id for s in seqs[g]] for g in ugv_names},
                 "subproblems": stops_made, "subproblem_fallbacks": fallbacks})
    fixed = {}
    for _, g, _ in prelude:
        fixed[g] = fixed.get(g, 0) + 1
    return b, fixed, info



def _land_airborne(b: PlanBuilder, groups) -> list:
    """From a mid-mission state: UAVs in the air (or partly drained) first land at the ground point
    nearest them, where their UGV comes to recharge them (always reachable: the instance check
    guarantees it), in landing order. Returns the (uav, ugv, point) recharges made."""
    done = []
    for g, uavs in groups.items():
        flying = [u for u in uavs if b.uavs[u].needs_landing]
        land = {u: b.nearest_ground(b.uavs[u].pos) for u in flying}
        for u in sorted(flying, key=lambda u: b.uavs[u].t + b.rules.flight_s(b.fly[b.uavs[u].pos, land[u]])):
            b.recharge(u, g, land[u])
            done.append((u, g, land[u]))
    return done



def _energy_ok(b: PlanBuilder, uavs, routes_v, dest) -> bool:
    """The VRP's sorties (its energies rounded) within the battery, by the sortie algebra."""
    return all(spare >= 0.0 for u, sorties in zip(uavs, routes_v)
               for spare in b.clock.spares_m(b.uavs[u].pos, b.uavs[u].battery, [(s, dest) for s in sorties]))


def _star_sorties(b: PlanBuilder, uavs, tasks, dest):
    """Fallback for one subproblem: everyone first flies to the stop, then the UAVs share
    nearest-neighbour sorties from it (always feasible: every task is within half range)."""
    routes = {u: [] for u in uavs}
    for u in uavs:
        if b.uavs[u].pos != dest or b.uavs[u].needs_landing:
            routes[u].append([])
    left = list(tasks)
    k = 0
    full = b.rules.full_j
    while left:
        u = uavs[k % len(uavs)]
        k += 1
        pos, battery, sortie = dest, full, []
        while True:
            ok = [j for j in left if b.rules.battery_ok(battery - b.energy(pos, j) - b.energy(j, dest))]
            if not ok:
                break
            j = min(ok, key=lambda j: b.fly[pos, j])
            battery -= b.energy(pos, j)
            pos = j
            sortie.append(j)
            left.remove(j)
        if not sortie:
            raise RuntimeError("a task lies beyond the round-trip range of its stop")
        routes[u].append(sortie)
    if not any(routes.values()):
        routes[uavs[0]].append([])  # the stop itself must be visited
    return [routes[u] for u in uavs]


def finish(b: PlanBuilder, groups) -> bool:
    """UAVs still airborne (only from a mid-mission state) land at the nearest ground point on
    their UGV; True when every task is visited."""
    for g, uavs in groups.items():
        for u in uavs:
            if b.uavs[u].needs_landing:
                b.recharge(u, g, b.nearest_ground(b.uavs[u].pos))
    return b.all_visited()


def apply_sorties(b: PlanBuilder, ugv: str, uavs, routes_v, dest) -> None:
    """Add one stop's sorties (per UAV, a list of task lists ending at `dest`) in landing order, so
    the UGV recharges UAVs first come, first served."""
    pending = {u: list(r) for u, r in zip(uavs, routes_v) if r}
    clock = b.clock
    while pending:
        def landing(u):
            track = b.uavs[u]
            return clock.landing(track.t, track.battery, clock.metres(track.pos, pending[u][0], dest))[0]
        u = min(pending, key=lambda name: (landing(name), name))
        sortie = pending[u].pop(0)
        for j in sortie:
            b.visit(u, j)
        b.recharge(u, ugv, dest)
        if not pending[u]:
            del pending[u]
