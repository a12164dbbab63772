"""Merge a sortie into the same UAV's next one: one recharge fewer (a landing that is its point's
only visit is flown over instead)."""
from __future__ import annotations

from ..engine import Operator


class Merge(Operator):
    def focuses(self, search):
        return [(u, j) for u, ss in search.plan.sorties.items() for j in range(len(ss) - 1)]

    def evaluate(self, search, focus):
        u, j = focus
        view = search.timer
        plan = search.plan.edited((u,), orders=True)
        tasks, land, _ = plan.sorties[u][j]
        over = []
        if view.only_visit(search, u, j):
            over = [land]
            view.fly_over(plan, u, j)
        plan.sorties[u][j + 1][0] = tasks + over + plan.sorties[u][j + 1][0]
        view.drop(plan, u, j)
        return search.improving(plan)
