"""The exact optimum for teams of several UAVs and UGVs, by label setting.

Each UGV's recharges form one sequence on it, and the simulator's times follow event by event: the
next recharge is of some UAV x on some UGV y; x took off from its last landing point at the end of
its last recharge and flies a sortie (tasks T, landing point h); the recharge starts at max(x's
landing, y's arrival at h) and ends recharge_s later, freeing both there. A state is (visited set,
every UGV's point, every UAV's point) with times (every UGV free, every UAV free); a label with no
later time than another of the same state is at least as good, because every later start is a max
of sums of those times. Labels are settled (A*) in order of a bound on every completion: the later
of the latest UGV time, and what the tasks left need (at least so many sorties and so much flight, by
a dynamic program over the sets of tasks: each sortie's recharge on some UGV and its flight on some
UAV, shared out over them at best). Once all is visited that bound is the latest UGV time, the
mission time (every UAV's time is one of its recharges' ends), so the first complete label settled
is optimal and labels that cannot beat the optimum are never expanded; the same bound above an upper
bound (a known plan's time) prunes. The UAVs are alike
and so are the UGVs, so labels are compared with the vehicles of each kind in a canonical order:
a state and the same state with two UAVs swapped are one (10-task 2-2 missions: about 3x fewer labels).
"""
from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass

import numpy as np

from ..problem.instance import Instance
from ..problem.rules import rules_of
from .sorties import SortieTable

EPS_S = 1e-7


@dataclass
class SearchResult:
    value: float  # optimal mission time (s), or the proven lower bound when not finished
    finished: bool
    events: list  # (uav index, ugv index, take-off ground, landing ground, task mask), in settling order
    labels: int


@dataclass(frozen=True)
class Start:
    """Where the search starts: each UGV's and each UAV's ground point (index into the table's ground
    points) and the time it is free there, every UAV with a full battery (it just recharged)."""

    ugv_points: tuple
    uav_points: tuple
    ugv_times: tuple
    uav_times: tuple


def completion_tables(flight_s: np.ndarray, ground_bit: np.ndarray) -> tuple:
    """(sorties, flight) over every set S of open tasks: at least how many sorties and how many
    seconds of flight, from any take-off point, visit all of S (a sortie visits its tasks and its
    landing point); inf where some task of S is out of every sortie's reach."""
    size = flight_s.shape[2]
    by_landing = flight_s.min(axis=0)  # [G(landing), 2^m]: the shortest from any take-off point
    visits = np.arange(size)[None, :] | ground_bit[:, None]
    cheapest = np.full(size, np.inf)
    np.minimum.at(cheapest, visits.ravel(), by_landing.ravel())
    cheapest[0] = np.inf  # a sortie that visits nothing new covers nothing
    covers = np.flatnonzero(np.isfinite(cheapest))
    cost = cheapest[covers]
    sorties, flight = np.zeros(size), np.zeros(size)
    for S in range(1, size):  # S & ~cover < S: every smaller set is done
        hit = (covers & S) != 0
        if not hit.any():
            sorties[S] = flight[S] = np.inf
            continue
        rest = S & ~covers[hit]
        sorties[S] = 1.0 + sorties[rest].min()
        flight[S] = (cost[hit] + flight[rest]).min()
    return sorties, flight


def still_needed(ugv_total, uav_total, sorties, flight, recharge_s: float, n_ugvs: int, n_uavs: int):
    """The mission ends no sooner than this: every sortie left ends in a recharge on some UGV and flies
    on some UAV, each after its time now (`ugv_total`, `uav_total`: the sums of those times)."""
    return np.maximum((ugv_total + sorties * recharge_s) / n_ugvs,
                      (uav_total + flight + sorties * recharge_s) / n_uavs)


def search(inst: Instance, table: SortieTable, flight_s: np.ndarray, upper_bound_s: float,
           time_limit_s: float, start: Start | None = None, goal: tuple | None = None) -> SearchResult:
    """flight_s: [G, G, 2^m] sortie flight times, inf where over the battery. `start`: where the
    vehicles are (None: the team at the depot at time 0); the UAVs and UGVs searched are its.
    `goal`: (UGV points, UAV points) where they must end (None: anywhere)."""
    G, _, size = flight_s.shape
    full = size - 1
    masks = np.arange(size)
    nodes = inst.road_nodes[table.ground]
    road_s = rules_of(inst).drive_s(inst.roads.distances[np.ix_(nodes, nodes)])
    if start is None:
        depot = int(np.flatnonzero(table.ground == inst.index(inst.depot))[0])
        n_uavs, n_ugvs = len(inst.team.uavs), len(inst.team.ugvs)
        start = Start((depot,) * n_ugvs, (depot,) * n_uavs, (0.0,) * n_ugvs, (0.0,) * n_uavs)
    n_uavs, n_ugvs = len(start.uav_points), len(start.ugv_points)
    R = rules_of(inst).recharge_duration(0.0)  # the fixed model (exact.planner refuses the linear one)
    cutoff = upper_bound_s + EPS_S
    sorties_left, flight_left = completion_tables(flight_s, table.ground_bit)
    fronts: dict = {}
    parents: list = []  # label id -> (parent id, uav, ugv, take-off, landing, mask)
    counter = itertools.count()
    # the UAVs are alike and so are the UGVs: a state with two of them swapped is the same state, so labels
    # are compared in a canonical order of the vehicles (each side sorted by point, then time); not with a
    # goal, which names where each vehicle must end
    symmetric = goal is None

    def canonical(S, ugvs, pos, times):
        if not symmetric:
            return (S, ugvs, pos), times
        g_points, g_times = _in_order(ugvs, times[:n_ugvs])
        u_points, u_times = _in_order(pos, times[n_ugvs:])
        return (S, g_points, u_points), g_times + u_times

    state0 = (0, tuple(start.ugv_points), tuple(start.uav_points))
    times0 = tuple(map(float, start.ugv_times)) + tuple(map(float, start.uav_times))  # the UGVs' times, then the UAVs'
    key0, ctimes0 = canonical(*state0, times0)
    fronts[key0] = [(ctimes0, 0)]
    parents.append(None)
    first = max(max(times0[:n_ugvs]), still_needed(sum(times0[:n_ugvs]), sum(times0[n_ugvs:]), sorties_left[full],
                                                    flight_left[full], R, n_ugvs, n_uavs))
    heap = [(first, next(counter), 0, key0, state0, times0)]
    t0 = time.perf_counter()
    popped = 0
    while heap:
        t_latest, _, lid, key, state, times = heapq.heappop(heap)
        if all(lid != other for _, other in fronts.get(key, [])):
            continue  # dominated after it was queued
        S, ugvs, pos = state
        if S == full and (goal is None or (ugvs, pos) == goal):
            return SearchResult(t_latest, True, _events(parents, lid), len(parents))
        popped += 1
        if popped % 256 == 0 and time.perf_counter() - t0 > time_limit_s:
            return SearchResult(t_latest, False, [], len(parents))
        tasks = masks[(masks & S) == 0]
        new_masks = S | tasks[None, :] | table.ground_bit[:, None]  # [G, k]
        complete = new_masks == full
        need_sorties, need_flight = sorties_left[full & ~new_masks], flight_left[full & ~new_masks]  # [G, k]
        ugv_sum, uav_sum = sum(times[:n_ugvs]), sum(times[n_ugvs:])
        for y in range(n_ugvs):
            arrive = times[y] + road_s[ugvs[y]]  # [G] UGV y at each landing point
            # an incomplete state needs one more recharge, on some UGV: it ends a recharge after that
            # UGV is free at the earliest (this one once its recharge below ends, another where it is)
            others = min((times[z] for z in range(n_ugvs) if z != y), default=np.inf)
            for x in range(n_uavs):
                land = times[n_ugvs + x] + flight_s[pos[x]][:, tasks]  # [G, k]
                end = np.maximum(land, arrive[:, None]) + R
                least = np.where(complete, end, np.maximum(end, np.minimum(end, others) + R))
                least = np.maximum(least, still_needed(ugv_sum - times[y] + end, uav_sum - times[n_ugvs + x] + end,
                                                       need_sorties, need_flight, R, n_ugvs, n_uavs))
                hs, ks = np.nonzero(least <= cutoff)
                for h, k in zip(hs.tolist(), ks.tolist()):
                    e = float(end[h, k])
                    nt = list(times)
                    nt[y] = nt[n_ugvs + x] = e
                    nt = tuple(nt)
                    nstate = (int(new_masks[h, k]), ugvs[:y] + (h,) + ugvs[y + 1:], pos[:x] + (h,) + pos[x + 1:])
                    nkey, ctimes = canonical(*nstate, nt)
                    if _insert(fronts, nkey, ctimes, len(parents)):
                        parents.append((lid, x, y, pos[x], h, int(tasks[k])))
                        heapq.heappush(heap, (max(max(nt[:n_ugvs]), float(least[h, k])), next(counter),
                                              len(parents) - 1, nkey, nstate, nt))
    return SearchResult(np.inf, True, [], len(parents))  # nothing within the upper bound


def _in_order(points: tuple, times: tuple) -> tuple:
    """(points, times) of alike vehicles sorted by point, then time (one or two vehicles without a sort:
    the search's hot path)."""
    if len(points) == 1:
        return points, times
    if len(points) == 2:
        if (points[0], times[0]) <= (points[1], times[1]):
            return points, times
        return (points[1], points[0]), (times[1], times[0])
    pairs = sorted(zip(points, times))
    return tuple(p for p, _ in pairs), tuple(t for _, t in pairs)


def _insert(fronts: dict, key, times: tuple, lid: int) -> bool:
    """Add the label unless one of the state's labels is no later in every time; drop those it beats."""
    front = fronts.get(key)
    if front is None:
        fronts[key] = [(times, lid)]
        return True
    for other, _ in front:  # (loops, not all(): the search's hot path)
        for a, b in zip(other, times):
            if a > b + EPS_S:
                break
        else:
            return False  # no later in every time
    kept = []
    for o, i in front:
        for a, b in zip(o, times):
            if b > a + EPS_S:
                kept.append((o, i))  # earlier somewhere: not beaten
                break
    kept.append((times, lid))
    front[:] = kept
    return True


def _events(parents: list, lid: int) -> list:
    out = []
    while parents[lid] is not None:
        parent, x, y, take_off, landing, mask = parents[lid]
        out.append((x, y, take_off, landing, mask))
        lid = parent
    return out[::-1]
