"""Outer level, step 1: the minimum set cover of refuel stops (paper appendix, eqs. 1-4).

Candidates are ground points; a task is covered by a stop within the UAV coverage radius (half the
flight range, so a stop -> task -> stop round trip fits one battery). Solved with OR-Tools CP-SAT.
"""
from __future__ import annotations

import numpy as np


class CoverError(ValueError):
    """Some task has no candidate stop within the coverage radius."""


def coverage_matrix(dist: np.ndarray, tasks, candidates, radius: float) -> np.ndarray:
    """[len(tasks), len(candidates)] bool: candidate j covers task i."""
    tasks, candidates = np.asarray(tasks, dtype=int), np.asarray(candidates, dtype=int)
    return dist[np.ix_(tasks, candidates)] <= radius


def min_set_cover(dist: np.ndarray, tasks, candidates, radius: float, forced=(), exactly: int | None = None,
                  time_limit: float = 5.0, seed: int = 0) -> list:
    """Indices (into `dist`) of a minimum set of `candidates` covering every task in `tasks`.

    `forced` candidates are always chosen (the depot counts as a refuel stop, as in the paper);
    `exactly` asks for a cover of that size instead of the minimum (used to try larger covers).
    Raises CoverError when some task cannot be covered at all.
    """
    from ortools.sat.python import cp_model

    tasks, candidates = list(map(int, tasks)), list(map(int, candidates))
    cover = coverage_matrix(dist, tasks, candidates, radius)
    for i, t in enumerate(tasks):
        if not cover[i].any():
            raise CoverError(f"task index {t} is farther than {radius:.0f} m from every candidate stop")
    model = cp_model.CpModel()
    x = [model.NewBoolVar(f"x{j}") for j in range(len(candidates))]
    for i in range(len(tasks)):
        model.AddBoolOr([x[j] for j in np.flatnonzero(cover[i])])
    for f in forced:
        if f in candidates:
            model.Add(x[candidates.index(f)] == 1)
    if exactly is not None:
        model.Add(sum(x) == exactly)
    # Minimise the stop count; among minimum covers prefer short task-to-stop distances (a tie-break
    # the paper leaves open): the secondary term is the distance of each task to its nearest chosen
    # stop, bounded by the primary weight so it never trades a stop for distance.
    y = {}
    cost_terms = []
    for i in range(len(tasks)):
        for j in np.flatnonzero(cover[i]):
            y[i, j] = model.NewBoolVar(f"y{i}_{j}")
            model.AddImplication(y[i, j], x[j])
            cost_terms.append(int(dist[tasks[i], candidates[j]]) * y[i, j])
        model.AddExactlyOne([y[i, j] for j in np.flatnonzero(cover[i])])
    big = int(radius) * (len(tasks) + 1) + 1
    model.Minimize(big * sum(x) + sum(cost_terms))
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = 1
    solver.parameters.random_seed = int(seed)
    status = solver.Solve(model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        if exactly is not None:
            return []
        return greedy_set_cover(cover, candidates, forced)  # CP-SAT out of time: the classic greedy
    return [candidates[j] for j in range(len(candidates)) if solver.Value(x[j])]


def greedy_set_cover(cover: np.ndarray, candidates: list, forced=()) -> list:
    """Chvatal's greedy cover: repeatedly take the candidate covering the most uncovered tasks."""
    chosen = [c for c in candidates if c in set(forced)]
    left = np.ones(cover.shape[0], dtype=bool)
    for c in chosen:
        left &= ~cover[:, candidates.index(c)]
    while left.any():
        j = int(np.argmax(cover[left].sum(axis=0)))
        chosen.append(candidates[j])
        left &= ~cover[:, j]
    return chosen


def assign_to_stops(dist: np.ndarray, tasks, stops, radius: float) -> dict:
    """Each task to its nearest stop within the coverage radius (the paper's subproblem division).

    Returns stop -> list of task indices; a stop that is itself a task gets itself.
    """
    stops = list(map(int, stops))
    out = {s: [] for s in stops}
    for t in map(int, tasks):
        d = dist[t, stops]
        ok = np.flatnonzero(d <= radius)
        pick = ok[np.argmin(d[ok])] if len(ok) else int(np.argmin(d))
        out[stops[pick]].append(t)
    return out
