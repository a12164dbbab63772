"""The search engine: the state a search works on, one pass of an operator, the first-improvement
descent and the iterated search (perturb the best plan, descend again), with their stopping rules.

An operator (one module of moves/) has
- `focuses(search)`: what one pass goes over, in order, read from the plan as the pass starts
  (drawn from search.rng where the pass is shuffled);
- `evaluate(search, focus)`: the improving Move at that focus, or None; the plan is left as it is;
- `apply(search, move)`: make the move (Search.take);
- `sweep`: whether a pass goes on to the next focus after an improvement (else it ends there).
Plans are never changed in place once a search holds them: a move's plan is a new one
(SearchPlan.edited shares what the move leaves alone).
"""
from __future__ import annotations

import math
import time
from typing import NamedTuple

EPS_T = 1e-6


class Move(NamedTuple):
    timing: tuple  # (finish, metres flown) of the plan after the move
    plan: object  # the plan after the move


def improves(res, cur) -> bool:
    """`res` (finish, flown) beats `cur`: sooner, or as soon and fewer metres flown."""
    return res is not None and (res[0] < cur[0] - EPS_T or (res[0] <= cur[0] + EPS_T and res[1] < cur[1] - 1e-6))


def searches_on(deadline: float, rounds: int | None, done: int, patience: int | None, idle: int) -> bool:
    """The iterated search's stopping rule: go on before the deadline, while fewer than `rounds`
    perturbations are done and fewer than `patience` in a row found nothing better (each None: no
    such bound)."""
    return (time.perf_counter() < deadline and (rounds is None or done < rounds)
            and (patience is None or idle < patience))


class Search:
    """A plan, its timing by `timer` (None: infeasible), the random stream and the deadline."""

    def __init__(self, plan, timer, rng, deadline: float = math.inf, always=frozenset()):
        self.plan, self.timer, self.rng, self.deadline = plan, timer, rng, deadline
        self.always = always  # points visited whatever the plan does (no landing needs to keep them)
        self.cur = timer.evaluate(plan)
        self._memo = {}

    def out_of_time(self) -> bool:
        return time.perf_counter() > self.deadline

    def improving(self, plan) -> Move | None:
        """`plan` as a Move when it beats the current plan."""
        res = self.timer.evaluate(plan)
        return Move(res, plan) if improves(res, self.cur) else None

    def first(self, plans) -> Move | None:
        """The first of `plans` (an iterable: made as it is read) that beats the current plan."""
        return next((m for m in map(self.improving, plans) if m is not None), None)

    def best(self, plans, best: Move | None = None) -> Move | None:
        """The best of `plans` that beats the current plan, or `best` if none beats that too."""
        for plan in plans:
            res = self.timer.evaluate(plan)
            if improves(res, self.cur) and (best is None or res < best.timing):
                best = Move(res, plan)
        return best

    def take(self, move: Move) -> None:
        self.plan, self.cur = move.plan, move.timing
        self._memo.clear()

    def memo(self, key, compute):
        """compute(plan) of the current plan, computed once per plan."""
        if key not in self._memo:
            self._memo[key] = compute(self.plan)
        return self._memo[key]

    def start(self, plan, u, j) -> int:
        """Where sortie j of UAV u takes off: the previous landing, or the UAV's start."""
        return plan.sorties[u][j - 1][1] if j > 0 else self.timer.start_of(u)


class Operator:
    """An operator's defaults: a first-improvement pass over no focus."""

    sweep = False

    def focuses(self, search):
        return ()

    def evaluate(self, search: Search, focus) -> Move | None:
        raise NotImplementedError

    def apply(self, search: Search, move: Move) -> None:
        search.take(move)


def run(op: Operator, search: Search) -> bool:
    """One pass of `op` (until the deadline); True when it improved the plan."""
    improved = False
    for focus in op.focuses(search):
        if search.out_of_time():
            break
        move = op.evaluate(search, focus)
        if move is not None:
            op.apply(search, move)
            if not op.sweep:
                return True
            improved = True
    return improved


def descend(search: Search, operators, tidy=()) -> None:
    """First improvement: the operators in order, back to the first after any improves, until none
    does or the deadline; the `tidy` operators run first and after every improvement."""
    for op in tidy:
        run(op, search)
    while time.perf_counter() < search.deadline:
        if not any(run(op, search) for op in operators):
            return
        for op in tidy:
            run(op, search)


def iterate(search: Search, operators, kick, tidy=(), rounds: int | None = None,
            patience: int | None = None) -> Move:
    """Descend, then (searches_on) perturb the best plan by `kick` (2 to 4 random moves) and descend
    again, keeping the better. Returns the best as a Move."""
    descend(search, operators, tidy)
    best = Move(search.cur, search.plan.copy())
    done = idle = 0
    while searches_on(search.deadline, rounds, done, patience, idle):
        done += 1
        idle += 1
        search.take(Move(best.timing, best.plan.copy()))  # the perturbation must not touch the best
        if not kick(search, int(search.rng.integers(2, 5))):
            continue
        descend(search, operators, tidy)
        if improves(search.cur, best.timing):
            best = Move(search.cur, search.plan.copy())
            idle = 0
    return best
