"""`exact` and `lower-bound`: references to measure the other planners against (exact: small missions).

exact (1 UAV, 1 UGV): with one UAV and one UGV every recharge starts with both vehicles at the same
ground point and battery full, and the next recharge starts at the later of the two arrivals at the
next landing point (simulate(): max(UAV landing, UGV arrival)). So the mission time is the sum over
sorties of max(flight / uav_speed, road / ugv_speed) + recharge_s, and the shortest path over
(visited set, ground point) is the optimum of every plan the simulator accepts. Larger teams (several
UAVs, several UGVs): the label-setting search of label_search.py over every UGV's recharge sequence.

lower-bound, any mission from the depot: the relaxation of mission_bound.py; on missions the exact
search takes, also its bound after a time limit and, with one UGV (m UAVs), this one. The recharges
form one sequence p_1..p_k on the UGV, and every plan satisfies both
  A: T >= max(road(depot, p_1) / ugv_speed, L_1 / uav_speed) + sum_j recharge_s
          + sum_j road(p_j, p_j+1) / ugv_speed                      (the UGV's own timeline)
  B: T >= sum_j (L_j / uav_speed + recharge_s) / m                   (the UAVs' timelines, averaged)
where L_j is sortie j's flight. Hence T >= lam A + (1 - lam) B for every lam in [0, 1]; the DP
minimises that over relaxed sortie sequences (each sortie may take off from any ground point) and
the bound is the best over a grid of lam. It is a bound, not an optimum: the plan returned beside it
is the better of the one-UAV optimum and greedy-construct.
"""
from __future__ import annotations

import time

import numpy as np

from ..planners.greedy_construct import plan_greedy_construct
from ..problem.errors import InputError
from ..problem.instance import Instance
from ..simulation.plan import Plan, recharge, visit
from ..problem.rules import FIXED, rules_of
from ..simulation.simulator import simulate
from .dp import solve
from .label_search import search
from .mission_bound import IDEA, mission_lower_bound
from .sorties import SortieTable, build_sortie_table

MAX_TASKS = 10
HARD_MAX_TASKS = 13  # 3^13 moves: minutes, and tables of 8192 sets per pair of ground points
LAMBDAS = np.linspace(0.0, 1.0, 21)
EXACT_TIME_LIMIT_S = 60.0  # the several-UAV search: refuse rather than run on
BOUND_TIME_LIMIT_S = 10.0  # lower-bound: how long the exact search may try to close the gap


def _check_request(inst: Instance, method: str, max_tasks: int, sized: bool = True) -> None:
    """`max_tasks` in range, at most that many task points (`sized`: exact; lower-bound bounds any
    size) and `inst` planned from the depot: what both methods refuse first."""
    if not 1 <= max_tasks <= HARD_MAX_TASKS:
        raise InputError("max_tasks", f"must be between 1 and {HARD_MAX_TASKS}, got {max_tasks}")
    if sized and len(inst.tasks) > max_tasks:
        raise InputError("tasks", f"{method} solves instances of at most {max_tasks} task points "
                                  f"(this one has {len(inst.tasks)})")
    if inst.state is not None:
        raise InputError("state", f"{method} plans from the depot only, not from a mission under way")


def recharge_s(inst: Instance) -> float:
    """What every recharge lasts under the fixed model (the kernel's rule; linear is refused above)."""
    return rules_of(inst).recharge_duration(0.0)


def _flight_ok(inst: Instance, length: np.ndarray) -> np.ndarray:
    rules = rules_of(inst)
    return rules.battery_ok(rules.full_j - rules.energy_j(length))


def _road_times(inst: Instance, table: SortieTable) -> np.ndarray:
    nodes = inst.road_nodes[table.ground]
    return rules_of(inst).drive_s(inst.roads.distances[np.ix_(nodes, nodes)])


def one_uav_optimum(inst: Instance, table: SortieTable):
    """(optimal mission time in s, the UAV's steps, the UGV's steps, for uav and ugv names)."""
    rules = rules_of(inst)
    # each sortie leaves a recharge with both vehicles and a full battery, so its cost is the kernel's
    # recharge end measured from that departure: max(flight, drive) + the recharge's duration
    cost = rules.recharge_ends(rules.flight_s(table.length), _road_times(inst, table)[:, :, None],
                               rules.full_j - rules.energy_j(table.length))
    cost[~_flight_ok(inst, table.length)] = np.inf
    depot = int(np.flatnonzero(table.ground == inst.index(inst.depot))[0])
    result = solve(cost, table.ground_bit, None, depot)
    return result


def _steps(inst: Instance, table: SortieTable, moves, uav: str, ugv: str):
    uav_steps, ugv_steps = [], []
    for mv in moves:
        for j in table.order(mv.take_off, mv.landing, mv.tasks):
            uav_steps.append(visit(inst.tasks[j].id))
        point = inst.tasks[int(table.ground[mv.landing])].id
        uav_steps.append(recharge(point, ugv))
        ugv_steps.append(recharge(point, uav))
    return uav_steps, ugv_steps


def one_ugv_lower_bound(inst: Instance, table: SortieTable) -> float:
    """The best lam A + (1 - lam) B over LAMBDAS (module docstring), in seconds."""
    R = recharge_s(inst)
    m_uavs = len(inst.team.uavs)
    flight = sortie_flight_s(inst, table)  # [G, G, 2^m]
    any_take_off = flight.min(axis=0)  # [G(landing), 2^m]
    road = _road_times(inst, table)
    depot = int(np.flatnonzero(table.ground == inst.index(inst.depot))[0])
    from_depot = flight[depot]  # [G, 2^m]
    best = 0.0
    with np.errstate(invalid="ignore"):  # 0 * inf where lam is 0 or 1; infeasible sorties stay inf below
        for lam in LAMBDAS:
            uav_part = (1.0 - lam) * (any_take_off + R) / m_uavs  # [G, 2^m]
            cost = lam * (R + road[:, :, None]) + uav_part[None, :, :]
            cost[np.broadcast_to(~np.isfinite(any_take_off)[None], cost.shape)] = np.inf
            first = (lam * (np.maximum(road[depot][:, None], from_depot) + R)
                     + (1.0 - lam) * (from_depot + R) / m_uavs)
            first[~np.isfinite(from_depot)] = np.inf
            value = solve(cost, table.ground_bit, first, depot).value
            best = max(best, value)
    return float(best)


def _finish(inst: Instance, plan: Plan, t0: float) -> Plan:
    result = simulate(inst, plan, check_claim=False)
    if not result.feasible:  # a bug in this module: never hand it out
        raise RuntimeError(f"exact planner built an infeasible plan: {result.violations[0]}")
    plan.mission_time_s = result.mission_time_s
    plan.planner["seconds"] = round(time.perf_counter() - t0, 4)
    return plan


def _trivial(inst: Instance, method: str, t0: float) -> Plan | None:
    if len(inst.start_visited()) < len(inst.tasks):
        return None
    empty = Plan(inst.name, {n: [] for n in inst.team.uavs}, {n: [] for n in inst.team.ugvs}, 0.0,
                 {"method": method, "optimal": True, "lower_bound_s": 0.0})
    return _finish(inst, empty, t0)


def sortie_flight_s(inst: Instance, table: SortieTable) -> np.ndarray:
    """[G, G, 2^m] seconds of each shortest sortie of `table`, inf where it would not keep the reserve."""
    return rules_of(inst).flight_s(np.where(_flight_ok(inst, table.length), table.length, np.inf))


def _best_known(inst: Instance, table: SortieTable, single) -> Plan:
    """The better of the one-UAV optimum (the other UAVs stay at the depot) and greedy-construct."""
    uav, ugv = inst.team.uavs[0], inst.team.ugvs[0]
    u_steps, g_steps = _steps(inst, table, single.moves, uav, ugv)
    plan = Plan(inst.name, {n: (u_steps if n == uav else []) for n in inst.team.uavs},
                {n: (g_steps if n == ugv else []) for n in inst.team.ugvs}, None, {"plan_from": "one-UAV optimum"})
    plan.mission_time_s = simulate(inst, plan, check_claim=False).mission_time_s
    greedy = plan_greedy_construct(inst)
    if greedy.mission_time_s < plan.mission_time_s:
        greedy.planner = {"plan_from": "greedy-construct"}
        return greedy
    return plan


def _search_plan(inst: Instance, table: SortieTable, events) -> Plan:
    uavs = {n: [] for n in inst.team.uavs}
    ugvs = {n: [] for n in inst.team.ugvs}
    for x, y, take_off, landing, mask in events:
        name, ugv = inst.team.uavs[x], inst.team.ugvs[y]
        uavs[name] += [visit(inst.tasks[j].id) for j in table.order(take_off, landing, mask)]
        point = inst.tasks[int(table.ground[landing])].id
        uavs[name].append(recharge(point, ugv))
        ugvs[ugv].append(recharge(point, name))
    plan = Plan(inst.name, uavs, ugvs, None, {"plan_from": "exact search"})
    plan.mission_time_s = simulate(inst, plan, check_claim=False).mission_time_s
    return plan


def _label_search(inst: Instance, table: SortieTable, time_limit: float):
    """(plan, proven lower bound, finished) for a team of several UAVs or UGVs."""
    single = one_uav_optimum(inst, table)
    known = _best_known(inst, table, single)
    found = search(inst, table, sortie_flight_s(inst, table), known.mission_time_s, time_limit)
    if not found.finished:
        return known, found.value, False
    if not found.events:  # nothing beats the known plan: it is optimal
        return known, known.mission_time_s, True
    return _search_plan(inst, table, found.events), found.value, True


def _one_pair(inst: Instance) -> bool:
    """One UAV with one UGV: the dynamic program's team; larger teams take the label search."""
    return len(inst.team.uavs) == 1 and len(inst.team.ugvs) == 1


def _start(inst: Instance, method: str, max_tasks: int, time_limit: float, t0: float) -> tuple:
    """(time limit, the plan of a trivial instance or None, the sortie table): what both methods check first."""
    _check_request(inst, method, max_tasks)
    # one UAV with one UGV: every sortie leaves full, so a recharge's length is the sortie's own (any
    # model); the label search and the bound take every recharge to last the same
    if inst.params.recharge_model != FIXED and not _one_pair(inst):
        raise InputError("params.recharge_model", f"{method} handles the fixed recharge model only for several "
                         f"UAVs or UGVs (every recharge the same length), got {inst.params.recharge_model!r}")
    trivial = _trivial(inst, method, t0)
    return float(time_limit), trivial, None if trivial is not None else build_sortie_table(inst, inst.start_visited())


def plan_exact(inst: Instance, max_tasks: int = MAX_TASKS, time_limit: float | None = None, **_) -> Plan:
    """The proven optimum of an instance of at most `max_tasks` task points: a dynamic program for one
    UAV with one UGV, a label-setting search (at most `time_limit` s) for larger teams."""
    t0 = time.perf_counter()
    limit, trivial, table = _start(inst, "exact", max_tasks, EXACT_TIME_LIMIT_S if time_limit is None else time_limit,
                                   t0)
    if trivial is not None:
        return trivial
    if not _one_pair(inst):
        plan, value, finished = _label_search(inst, table, limit)
        if not finished:
            raise InputError("time_limit", f"the exact search for {len(inst.team.uavs)} UAVs and "
                                           f"{len(inst.team.ugvs)} UGVs did not finish in {limit:g} s"
                                           + "; use --method lower-bound")
        plan.planner = {"method": "exact", "optimal": True, "lower_bound_s": round(value, 3),
                        "bound": "label-setting search over the UGVs' recharge sequences: the optimum"}
        return _finish(inst, plan, t0)
    result = one_uav_optimum(inst, table)
    if not np.isfinite(result.value):
        raise InputError("tasks", "no plan can visit every task point (a task is out of every sortie's reach)")
    uav, ugv = inst.team.uavs[0], inst.team.ugvs[0]
    u_steps, g_steps = _steps(inst, table, result.moves, uav, ugv)
    plan = Plan(inst.name, {uav: u_steps}, {ugv: g_steps}, None,
                {"method": "exact", "optimal": True, "lower_bound_s": round(result.value, 3),
                 "bound": "dynamic program over (visited set, ground point): the optimum"})
    return _finish(inst, plan, t0)


def proves(inst: Instance) -> bool:
    """The exact search can prove an optimum of `inst`: at most MAX_TASKS task points, planned from the
    depot, every recharge the same length (or one UAV with one UGV)."""
    return (len(inst.tasks) <= MAX_TASKS and inst.state is None and len(inst.start_visited()) < len(inst.tasks)
            and (inst.params.recharge_model == FIXED or _one_pair(inst)))


def optimum_within(inst: Instance, upper_bound_s: float, time_limit_s: float) -> tuple:
    """(finished, plan): the optimum of `inst` (`proves` it) when it is shorter than `upper_bound_s`, a
    known plan's mission time; plan None when that plan is optimal or the search did not finish within
    `time_limit_s` (finished says which). The searches' exact stage (heuristics/search_pipeline.py)."""
    t0 = time.perf_counter()
    table = build_sortie_table(inst, inst.start_visited())
    if _one_pair(inst):
        result = one_uav_optimum(inst, table)
        if not result.value < upper_bound_s - 1e-6:
            return True, None
        uav, ugv = inst.team.uavs[0], inst.team.ugvs[0]
        u_steps, g_steps = _steps(inst, table, result.moves, uav, ugv)
        plan = Plan(inst.name, {uav: u_steps}, {ugv: g_steps}, None, {})
    else:
        found = search(inst, table, sortie_flight_s(inst, table), upper_bound_s, max(0.0, time_limit_s))
        if not found.finished or not found.events:
            return found.finished, None
        plan = _search_plan(inst, table, found.events)
    plan = _finish(inst, plan, t0)
    return True, (plan if plan.mission_time_s < upper_bound_s - 1e-6 else None)


def plan_lower_bound(inst: Instance, max_tasks: int = MAX_TASKS, time_limit: float | None = None, **_) -> Plan:
    """A proven lower bound for any team, from the depot, and the best plan known beside it.

    Every instance: the relaxation of mission_bound.py. Instances the exact search can take (at most
    `max_tasks` task points; several UAVs or UGVs with the fixed recharge model): also the one-UAV
    optimum (one UAV with one UGV), the relaxation above (one UGV) and the exact search's bound after
    `time_limit` s (the optimum when it finishes); the plan is the search's, else the better of the
    one-UAV optimum and greedy-construct. `optimal` is true only when the plan meets the bound."""
    t0 = time.perf_counter()
    _check_request(inst, "lower-bound", max_tasks, sized=False)
    trivial = _trivial(inst, "lower-bound", t0)
    if trivial is not None:
        return trivial
    relaxed = mission_lower_bound(inst)
    bound, how = relaxed.value_s, IDEA
    if len(inst.tasks) > max_tasks or not (inst.params.recharge_model == FIXED or _one_pair(inst)):
        plan = plan_greedy_construct(inst)
        plan.planner = {"plan_from": "greedy-construct"}
    else:
        table = build_sortie_table(inst, inst.start_visited())
        if _one_pair(inst):
            result = one_uav_optimum(inst, table)
            plan, searched, how = _best_known(inst, table, result), result.value, "the one-UAV optimum"
        else:
            limit = BOUND_TIME_LIMIT_S if time_limit is None else float(time_limit)
            plan, searched, finished = _label_search(inst, table, limit)
            if len(inst.team.ugvs) == 1:
                relaxed_one = one_ugv_lower_bound(inst, table)
                if relaxed_one > bound:
                    bound, how = relaxed_one, "the relaxation of one UGV's timeline"
            if finished:
                how = "the exact search (finished)"
            elif searched > bound:
                how = "the unfinished exact search"
        bound = max(bound, searched)
    plan.planner = {"method": "lower-bound", "lower_bound_s": round(bound, 3),
                    "optimal": bool(plan.mission_time_s <= bound + 0.1), "bound": how,
                    "plan_from": plan.planner.get("plan_from", "")}
    return _finish(inst, plan, t0)
