"""Plan edits and measures the moves share: cheapest insertion, the points a plan visits, where a
task is flown, and dropping a sortie with its recharge."""
from __future__ import annotations

from collections import Counter

import numpy as np

MAX_TARGETS = 6  # cheapest insertion places tried per moved task


def insert_costs(fly: np.ndarray, start: int, tasks: list, landing: int, task: int) -> np.ndarray:
    """[len(tasks) + 1] metres added by flying `task` at each place of the sortie start -> tasks -> landing."""
    path = [start] + tasks + [landing]
    a, b = np.array(path[:-1]), np.array(path[1:])
    return fly[a, task] + fly[task, b] - fly[a, b]


def cheapest_insert(fly: np.ndarray, start: int, tasks: list, landing: int, task: int) -> list:
    """`tasks` with `task` at its cheapest place."""
    i = int(np.argmin(insert_costs(fly, start, tasks, landing, task)))
    return tasks[:i] + [task] + tasks[i:]


def visits(plan) -> Counter:
    """How often the plan flies over or lands at each point."""
    c = Counter()
    for ss in plan.sorties.values():
        for tasks, land, *_ in ss:
            c.update(tasks)
            c[land] += 1
    return c


def locate(plan, task):
    """(uav, sortie, place) where `task` is flown, or None."""
    for u, ss in plan.sorties.items():
        for j, s in enumerate(ss):
            if task in s[0]:
                return u, j, s[0].index(task)
    return None


def drop_sortie(plan, u, j) -> None:
    """Remove sortie j of u and its recharge, renumbering u's later sorties (in place: u's sorties
    and the orders must be the edited plan's own)."""
    del plan.sorties[u][j]
    for h, order in plan.orders.items():
        plan.orders[h] = [(w, k - 1 if (w == u and k > j) else k) for w, k in order if not (w == u and k == j)]


def spare_m(search) -> dict:
    """uav -> per sortie of the current plan, the metres its battery has left at the landing."""
    def compute(plan):
        timer, clock = search.timer, search.timer.clock
        return {u: clock.spares_m(timer.start_of(u), timer.start_battery(u), [(s[0], s[1]) for s in ss])
                for u, ss in plan.sorties.items()}
    return search.memo("spare_m", compute)


def stop_block(ss: list, k: int) -> tuple:
    """(first, end) places of the sorties at stop k among one UAV's sorties of a stop plan (both
    where they would go when it has none there)."""
    first = next((i for i, s in enumerate(ss) if s[2] >= k), len(ss))
    return first, next((i for i, s in enumerate(ss) if s[2] > k), len(ss))
