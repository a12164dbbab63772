"""Drop a sortie that flies nothing: one recharge fewer (a stop plan's: GroupTimer refuses the plan
if that leaves a stop that must keep a landing without one)."""
from __future__ import annotations

from ..engine import Operator


class DropEmpty(Operator):
    def focuses(self, search):
        plan = search.plan
        return [(u, j) for u, j in search.timer.sortie_order(plan) if not plan.sorties[u][j][0]]

    def evaluate(self, search, focus):
        u, j = focus
        plan = search.plan.edited((u,), orders=True)
        search.timer.drop(plan, u, j)
        return search.improving(plan)
