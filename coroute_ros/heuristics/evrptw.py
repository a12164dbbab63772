"""Inner level: one subproblem's energy-constrained VRP with time windows (E-VRPTW), OR-Tools routing.

Per subproblem (source stop -> destination stop) the UAVs of one UGV start where they are (after
their last recharge, at their ready times), visit the subproblem's tasks and recharge at the
destination stop, where the UGV arrives at t_r (the time window's lower bound, paper eq. 6).
Following the paper, the destination is duplicated into recharge copies so a UAV can fly several
sorties from it; the energy dimension ("metres flown since the last recharge", capacity = the
flight range) is reset at each copy through its slack (cumul + slack == capacity, transit out
of a copy minus the capacity). A free virtual end follows the last recharge; a task may never be
followed by the end, so every route that flies ends with a recharge. A UAV with nothing to do
keeps an empty route (it stays on the ground where it is, battery full).

Beyond the paper: the UGV recharges one UAV at a time, so the recharge intervals at the
destination are kept disjoint (a disjunctive constraint over the copies' time intervals), and the
objective is the subproblem's makespan (global span of the time dimension) plus flight time and a
recharge count term, rather than total travel time alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .tsp import _metaheuristic

E_SCALE = 100  # energy in centimetres of flight
T_SCALE = 10  # time in 0.1 s
SYMMETRY = True
COPY_FACTOR = 1.0
FIRST = "PARALLEL_CHEAPEST_INSERTION"
# the disjunctive over optional copies stalls the search (all copies stay active); queueing is left to PlanBuilder
DISJ = False


@dataclass
class VehicleStart:
    pos: int  # task index where the UAV is
    t: float  # free from (s)
    used_m: float  # metres of flight already drawn from its battery
    must_land: bool  # airborne or partly drained: its route must end with a recharge


def solve_evrptw(dist: np.ndarray, tasks, dest: int, t_r: float, vehicles: list, range_m: float,
                 uav_speed: float, recharge_s: float, metaheuristic: str = "gls", time_limit: float = 1.0,
                 require_dest: bool = False, dest_busy_until: float = 0.0):
    """Routes per vehicle, each a list of sorties (lists of task indices) that all end with a
    recharge at `dest`; an empty list means the UAV stays. None when no solution was found.

    require_dest: at least one recharge at dest (the stop itself is an unvisited task).
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    tasks = [int(t) for t in tasks]
    V = len(vehicles)
    if not tasks and not require_dest and not any(v.must_land for v in vehicles):
        return [[] for _ in vehicles]
    if tasks:
        # enough copies for the star-flight lower bound on sorties plus slack; fewer copies keep
        # the search fast (the caller falls back to star sorties if the VRP finds nothing)
        star = 2.0 * float(dist[tasks, dest].sum())
        k_copies = min(len(tasks) + V, int(math.ceil(star / range_m * COPY_FACTOR)) + V + 1)
    else:
        k_copies = V
    # node layout: starts (V), end, tasks, recharge copies
    end = V
    first_task = V + 1
    first_copy = first_task + len(tasks)
    n = first_copy + k_copies
    pos = [v.pos for v in vehicles] + [-1] + tasks + [dest] * k_copies
    is_copy = np.zeros(n, dtype=bool)
    is_copy[first_copy:] = True
    cap = int(math.floor(range_m * E_SCALE)) - 1

    d = np.zeros((n, n), dtype=np.int64)
    pidx = np.array([p if p >= 0 else 0 for p in pos])
    d[:, :] = np.ceil(dist[np.ix_(pidx, pidx)] * E_SCALE).astype(np.int64)
    d[:, end] = 0
    d[end, :] = 0
    energy = d.copy()
    energy[is_copy, :] -= cap
    tt = np.ceil(d / E_SCALE / uav_speed * T_SCALE).astype(np.int64)
    rech = int(math.ceil(recharge_s * T_SCALE))
    tt[is_copy, :] += rech
    # arc cost: flight time, plus the UGV-occupied time of a recharge charged on arrival at a copy
    cost = np.ceil(d / E_SCALE / uav_speed * T_SCALE).astype(np.int64)
    cost[:, is_copy] += rech

    starts = list(range(V))
    manager = pywrapcp.RoutingIndexManager(n, V, starts, [end] * V)
    routing = pywrapcp.RoutingModel(manager)
    solver = routing.solver()
    cost_cb = routing.RegisterTransitMatrix(cost.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(cost_cb)
    e_cb = routing.RegisterTransitMatrix(energy.tolist())
    routing.AddDimension(e_cb, cap, cap, False, "energy")
    edim = routing.GetDimensionOrDie("energy")
    horizon = int((max(v.t for v in vehicles) + max(t_r, dest_busy_until)) * T_SCALE
                  + (tt.sum(axis=1).max() + rech) * (len(tasks) + k_copies + 2) + 10)
    t_cb = routing.RegisterTransitMatrix(tt.tolist())
    routing.AddDimension(t_cb, horizon, horizon, False, "time")
    tdim = routing.GetDimensionOrDie("time")
    tdim.SetGlobalSpanCostCoefficient(3)

    for vi, v in enumerate(vehicles):
        s = routing.Start(vi)
        used = int(math.ceil(v.used_m * E_SCALE))
        if used > cap:
            return None
        edim.CumulVar(s).SetValue(used)
        edim.SlackVar(s).SetValue(0)
        tdim.CumulVar(s).SetValue(int(math.ceil(v.t * T_SCALE)))
        tdim.SlackVar(s).SetValue(0)
        if v.must_land:
            routing.NextVar(s).RemoveValues([routing.End(w) for w in range(V)])
    t_lo = int(math.ceil(max(t_r, dest_busy_until) * T_SCALE))
    intervals = []
    for k in range(len(tasks)):
        idx = manager.NodeToIndex(first_task + k)
        edim.SlackVar(idx).SetValue(0)
        tdim.SlackVar(idx).SetValue(0)  # a UAV cannot wait in the air at a task (plans have no waits)
        routing.NextVar(idx).RemoveValues([routing.End(w) for w in range(V)])
    for c in range(k_copies):
        idx = manager.NodeToIndex(first_copy + c)
        solver.Add(edim.CumulVar(idx) + edim.SlackVar(idx) == cap)
        # cumul = landing; the recharge starts after the ground wait (the slack), not before t_r
        start = solver.IntVar(t_lo, 2 * horizon, f"start{c}")
        solver.Add(start == tdim.CumulVar(idx) + tdim.SlackVar(idx))
        if not (require_dest and c == 0):
            routing.AddDisjunction([idx], 0)
        intervals.append(solver.FixedDurationIntervalVar(start, rech, routing.ActiveVar(idx), f"recharge{c}"))
    # copies are interchangeable: use them in order (breaks symmetry, keeps the search small)
    for c in range(1, k_copies if SYMMETRY else 0):
        a, b = manager.NodeToIndex(first_copy + c - 1), manager.NodeToIndex(first_copy + c)
        solver.Add(routing.ActiveVar(b) <= routing.ActiveVar(a))
    if len(intervals) > 1 and DISJ:
        solver.Add(solver.DisjunctiveConstraint(intervals, "one_uav_at_a_time"))

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, FIRST)
    params.local_search_metaheuristic = _metaheuristic(metaheuristic)
    params.time_limit.FromMilliseconds(max(20, int(time_limit * 1000)))
    solution = routing.SolveWithParameters(params)
    if solution is None:
        return None
    out = []
    for vi in range(V):
        idx = solution.Value(routing.NextVar(routing.Start(vi)))
        sorties, cur = [], []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if is_copy[node]:
                sorties.append(cur)
                cur = []
            else:
                cur.append(pos[node])
            idx = solution.Value(routing.NextVar(idx))
        if cur:  # cannot happen: tasks never precede the end
            return None
        out.append(sorties)
    return out
