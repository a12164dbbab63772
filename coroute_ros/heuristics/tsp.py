"""Outer level, step 2: the order in which the UGVs drive to the refuel stops (OR-Tools routing).

With one UGV this is the paper's TSP from the depot over the set-cover stops. The mission ends when
the last UAV has recharged, so the UGV need not return: the tour is an open path (a free dummy end).
With several UGVs the stops are split among them as a min-max VRP whose per-stop cost is the road
time plus the estimated UAV work at that stop shared by the UAVs riding with that UGV.
"""
from __future__ import annotations

import math

import numpy as np

_SCALE = 10  # integer units: 0.1 s


def route_ugvs(road: np.ndarray, starts, stops, work=None, uavs_per_ugv=None, ugv_speed: float = 1.0,
               time_limit: float = 1.0, metaheuristic: str = "gls") -> list:
    """Split and order `stops` (road node ids) among UGVs starting at road nodes `starts`.

    road: [n, n] road distances (m) between road nodes; work: seconds of UAV work per stop (only
    used to balance several UGVs); uavs_per_ugv: UAVs riding with each UGV. Returns, per UGV, the
    list of positions into `stops` in driving order. Every stop is assigned to exactly one UGV.
    """
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    starts, stops = list(map(int, starts)), list(map(int, stops))
    m, s = len(starts), len(stops)
    if s == 0:
        return [[] for _ in range(m)]
    work = np.zeros(s) if work is None else np.asarray(work, dtype=float)
    uavs_per_ugv = [1] * m if uavs_per_ugv is None else list(uavs_per_ugv)
    if m == 1 and s == 1:
        return [[0]]
    # nodes: 0..m-1 UGV starts, m..m+s-1 stops, m+s the free end
    nodes = starts + stops
    n = m + s + 1
    end = m + s
    drive = np.zeros((n, n))
    drive[:m + s, :m + s] = road[np.ix_(nodes, nodes)] / ugv_speed
    drive[:, end] = 0.0
    drive[end, :] = 0.0
    if not np.isfinite(drive).all():
        raise ValueError("some refuel stop is not connected by road to a UGV start")
    manager = pywrapcp.RoutingIndexManager(n, m, list(range(m)), [end] * m)
    routing = pywrapcp.RoutingModel(manager)
    arc = [[int(math.ceil(drive[i, j] * _SCALE)) for j in range(n)] for i in range(n)]
    arc_cb = routing.RegisterTransitMatrix(arc)
    routing.SetArcCostEvaluatorOfAllVehicles(arc_cb)
    if m > 1:
        cbs = []
        for v in range(m):
            share = max(1, uavs_per_ugv[v])
            mat = [[arc[i][j] + (int(math.ceil(work[j - m] / share * _SCALE)) if m <= j < end else 0)
                    for j in range(n)] for i in range(n)]
            cbs.append(routing.RegisterTransitMatrix(mat))
        horizon = int(sum(sum(r) for r in arc) + work.sum() * _SCALE + 1)
        routing.AddDimensionWithVehicleTransits(cbs, 0, horizon, True, "load")
        routing.GetDimensionOrDie("load").SetGlobalSpanCostCoefficient(100)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = _metaheuristic(metaheuristic)
    params.time_limit.FromMilliseconds(max(100, int(time_limit * 1000)))
    if s <= 8 and m == 1:
        params.solution_limit = 2000  # tiny: stop early instead of burning the whole limit
    solution = routing.SolveWithParameters(params)
    if solution is None:  # no first solution in time (a loaded machine): a plain greedy split
        return _nearest_neighbour_split(drive[:m + s, :m + s], m, s)
    out = []
    for v in range(m):
        idx, seq = routing.Start(v), []
        while not routing.IsEnd(idx):
            node = manager.IndexToNode(idx)
            if m <= node < end:
                seq.append(node - m)
            idx = solution.Value(routing.NextVar(idx))
        out.append(seq)
    return out


def _nearest_neighbour_split(drive: np.ndarray, m: int, s: int) -> list:
    """Each UGV in turn takes the open stop nearest its last one (node ids: starts 0..m-1, stops m..)."""
    left = set(range(s))
    at = list(range(m))
    out = [[] for _ in range(m)]
    v = 0
    while left:
        k = min(left, key=lambda k: drive[at[v], m + k])
        out[v].append(k)
        left.remove(k)
        at[v] = m + k
        v = (v + 1) % m
    return out


def order_stops(road: np.ndarray, start: int, stops, ugv_speed: float = 1.0, time_limit: float = 1.0) -> list:
    """The paper's single-UGV TSP: `stops` (road nodes) in driving order from road node `start`."""
    order = route_ugvs(road, [start], stops, ugv_speed=ugv_speed, time_limit=time_limit)[0]
    return [int(stops[k]) for k in order]


def _metaheuristic(name: str):
    from ortools.constraint_solver import routing_enums_pb2

    table = {"gls": "GUIDED_LOCAL_SEARCH", "ts": "TABU_SEARCH", "sa": "SIMULATED_ANNEALING",
             "greedy-descent": "GREEDY_DESCENT"}
    if name not in table:
        from ..problem.errors import InputError
        raise InputError("metaheuristic", f"unknown metaheuristic {name!r}; choose from {', '.join(table)}")
    return getattr(routing_enums_pb2.LocalSearchMetaheuristic, table[name])
