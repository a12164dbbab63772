"""A lower bound on the mission time of any instance planned from the depot: every team, any size.

Three facts hold for every plan the simulator accepts (docs/PROBLEM.md section 1), where h_j is
the flight distance from task j to its nearest ground point and R_min(e) the shortest recharge
after a sortie that used e joules (every sortie starts full and ends in a recharge):
  - apart tasks: two aerial tasks i, j with h_i + d(i, j) + h_j beyond the usable range never share
    a sortie, so a set of tasks no two of which can (built greedily, farthest from the ground
    first) needs that many sorties, the one through j at least 2 h_j long;
  - flight: the sorties' aerial parts are paths between ground points through every aerial task,
    so their length is at least the cheapest assignment of a successor (a task or the nearest
    ground point) and a predecessor to every task (a path cover without the range, cycles allowed),
    and at least the apart tasks' 2 h_j; the sorties are at least flight / usable range;
  - landings: the sortie through task j lands at some ground point g no sooner than
    (d(depot, j) + d(j, g)) / uav_speed, nor before a UGV can drive there from the depot; g is
    one where h_j + d(j, g) is within the usable range, and a UGV must be there.
Hence the mission time T is at least each of
  UAVs' work:  (flight / uav_speed + the recharges' least total) / UAVs;
  UGVs' work:  for each apart task's earliest landing t, t + (the recharges that cannot start
               before t) / UGVs, and (the recharges' least total + the least total drive that
               reaches a landing point of every apart task, the tasks shared out among the UGVs)
               / UGVs: a UGV recharges one UAV at a time and stands still while it does;
  farthest:    a task's earliest landing plus its recharge.
It is far from tight at the paper's sizes (sorties longer than the range are allowed, and the UAVs
never wait): a certificate that a plan is within some factor of the optimum, not a measure of how near.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ortools.graph.python import linear_sum_assignment

from ..problem.instance import Instance
from ..problem.rules import rules_of

IDEA = ("relaxation (docs/PLANNERS.md, lower-bound): the UAVs' flight (a path cover of the aerial tasks) and "
        "recharges over the UAVs, the recharges over the UGVs after the apart tasks' earliest landings and with the "
        "drive to where they land, and the farthest task's earliest landing with its recharge")


@dataclass(frozen=True)
class MissionBound:
    value_s: float  # no plan of the instance ends sooner
    parts: dict  # "uav_work", "ugv_work", "farthest": each relaxation's bound (s)
    sorties: int  # every plan flies at least this many sorties
    flight_m: float  # ... and at least this far
    apart: tuple  # task ids no two of which can share a sortie


def path_cover_m(between: np.ndarray, home: np.ndarray) -> float:
    """The least length of paths from ground points to ground points through every task, without the
    range and allowing cycles: each task takes a successor (another task, or `home`: its nearest
    ground point) and a predecessor (another task, or its nearest ground point), every task the
    successor of at most one. `between`: [A, A] distances; `home`: [A]. Whole metres, rounded down."""
    count = len(home)
    if count == 0:
        return 0.0
    solver = linear_sum_assignment.SimpleLinearSumAssignment()
    # rows: the tasks, then a ground source per task; columns: the tasks, then a ground sink per task
    for i in range(count):
        for j in range(count):
            if i != j:
                solver.add_arc_with_cost(i, j, int(between[i, j]))
            solver.add_arc_with_cost(i, count + j, int(home[i]))  # task i flies home
            solver.add_arc_with_cost(count + i, j, int(home[j]))  # task j is the first of a sortie
            solver.add_arc_with_cost(count + i, count + j, 0)
    if solver.solve() != solver.OPTIMAL:  # every row can take its own sink: never infeasible
        raise RuntimeError("the path cover assignment did not solve")
    return float(solver.optimal_cost())


WALK_GROUPS = 12  # apart tasks the drive is taken over, at most (a walk through fewer is still a bound)
SHARED_WALK_GROUPS = 8  # ... when several UGVs share them out (3^k ways)


def drives_s(road_s: np.ndarray, start: int, groups: list) -> np.ndarray:
    """[2^k]: for every set of the k `groups` (arrays of point indices), the shortest drive from point
    `start` that stops at a point of each group in it (`road_s`: [G, G] seconds by the shortest
    roads), by a dynamic program over the sets of groups reached and the point where the drive is."""
    size = 1 << len(groups)
    covers = np.zeros(road_s.shape[0], dtype=np.int64)
    for b, points in enumerate(groups):
        covers[points] |= 1 << b
    best = np.full((size, road_s.shape[0]), np.inf)
    best[covers[start], start] = 0.0
    for reached in range(size):  # a drive only adds groups: every set is done before its supersets
        row = best[reached]
        if not np.isfinite(row).any():
            continue
        arrive = (row[:, None] + road_s).min(axis=0)  # [G] the shortest drive on to each point
        for point in np.flatnonzero(np.isfinite(arrive) & ((covers | reached) != reached)):
            more = reached | int(covers[point])
            best[more, point] = min(best[more, point], arrive[point])
    least = best.min(axis=1)
    sets = np.arange(size)
    for b in range(len(groups)):  # a drive that reaches more groups reaches these too
        without = sets[(sets >> b & 1) == 0]
        least[without] = np.minimum(least[without], least[without | 1 << b])
    return least


def walk_s(road_s: np.ndarray, start: int, groups: list) -> float:
    """The shortest drive from `start` that stops at a point of every group (drives_s)."""
    return float(drives_s(road_s, start, groups)[-1]) if groups else 0.0


def shared_drive_s(drives: np.ndarray, ugvs: int) -> float:
    """The least total drive of `ugvs` UGVs, each from the start, that between them stop at a point of
    every group: the groups shared out among them in every way (`drives`: drives_s)."""
    total = drives.copy()  # [set]: the least total of the UGVs so far that reach it
    for _ in range(ugvs - 1):
        more = total.copy()
        for reached in range(1, len(drives)):
            part = reached
            while part:  # the next UGV reaches `part`, the others the rest
                more[reached] = min(more[reached], total[reached ^ part] + drives[part])
                part = (part - 1) & reached
        total = more
    return float(total[-1])


def apart_tasks(home: np.ndarray, between: np.ndarray, range_m: float) -> list:
    """Indices of tasks no two of which fit one sortie, grown from each task in turn (farthest from
    the ground first); the largest set, then the one farthest from the ground."""
    fits = home[:, None] + between + home[None, :] <= range_m
    order = [int(i) for i in np.argsort(-home, kind="stable")]
    best: list = []
    for first in order:
        chosen = [first]
        for j in order:
            if j != first and not fits[j, chosen].any():
                chosen.append(j)
        if (len(chosen), home[chosen].sum()) > (len(best), home[best].sum() if best else -1.0):
            best = chosen
    return best


def mission_lower_bound(inst: Instance) -> MissionBound:
    """The module docstring's bound for `inst` (from the depot: inst.state is None)."""
    rules = rules_of(inst)
    visited = inst.start_visited()
    open_idx = np.array([i for i, t in enumerate(inst.tasks) if t.id not in visited], dtype=int)
    ground = inst.ground_indices
    dist = inst.flight_distances
    depot = inst.index(inst.depot)
    aerial = open_idx[~inst.is_ground[open_idx]] if len(open_idx) else open_idx
    home = dist[np.ix_(aerial, ground)].min(axis=1) if len(aerial) else np.zeros(0)
    between = dist[np.ix_(aerial, aerial)]
    range_m = rules.usable_range_m

    apart = apart_tasks(home, between, range_m) if len(aerial) else []
    flight_m = max(path_cover_m(between, home), 2.0 * float(home[apart].sum()) if apart else 0.0)
    sorties = max(len(apart), math.ceil(flight_m / range_m - 1e-9), 1 if len(open_idx) else 0)

    shortest = rules.recharge_duration(rules.full_j)  # a recharge of a full battery
    apart_recharge = [rules.recharge_duration(rules.full_j - rules.energy_j(2.0 * home[j])) for j in apart]
    # a recharge is convex in the energy put back (fixed: constant; linear: a clamped line): by Jensen
    # K of them take at least K times the one of their mean energy, which for both models does not
    # fall as K grows past `sorties`
    mean_used = rules.energy_j(flight_m) / sorties if sorties else 0.0
    recharges_s = max(sum(apart_recharge) + (sorties - len(apart)) * shortest,
                      sorties * rules.recharge_duration(rules.full_j - mean_used))
    uavs, ugvs = max(1, len(inst.team.uavs)), max(1, len(inst.team.ugvs))
    uav_work = (rules.flight_s(flight_m) + recharges_s) / uavs

    road_s = rules.drive_s(inst.roads.distances[np.ix_(inst.road_nodes[ground], inst.road_nodes[ground])])
    start = int(np.flatnonzero(ground == depot)[0])
    drive_s = road_s[start]  # [G] from the depot

    def earliest_landing(j: int) -> float:
        fly = (dist[depot, j] + dist[j, ground]) / rules.uav_speed
        return float(np.maximum(fly, drive_s).min())

    farthest = 0.0
    for j in open_idx:
        used = rules.energy_j(2.0 * float(dist[j, ground].min()))
        farthest = max(farthest, earliest_landing(int(j)) + rules.recharge_duration(rules.full_j - used))
    # where each apart task's sortie can land, and the drive that reaches one of those points for each
    landing_points = [np.flatnonzero(home[j] + dist[aerial[j], ground] <= range_m) for j in apart[:WALK_GROUPS]]
    if ugvs == 1:
        drive = walk_s(road_s, start, landing_points)
    else:  # the apart tasks' landing points shared out among the UGVs' drives
        drive = shared_drive_s(drives_s(road_s, start, landing_points[:SHARED_WALK_GROUPS]), ugvs)
    ugv_work = max((recharges_s + drive) / ugvs, math.ceil(sorties / ugvs) * shortest)
    landings = sorted(zip((earliest_landing(int(aerial[j])) for j in apart), apart_recharge))
    for k, (t, _) in enumerate(landings):  # the recharges of the apart tasks landing at t or later
        ugv_work = max(ugv_work, t + sum(d for _, d in landings[k:]) / ugvs)
    parts = {"uav_work": uav_work, "ugv_work": ugv_work, "farthest": farthest}
    return MissionBound(max(parts.values()), parts, sorties, flight_m,
                        tuple(inst.tasks[int(aerial[j])].id for j in apart))
