"""Merge a sortie into the same UAV's next one: one recharge fewer (a landing point nothing else
visits is flown over instead)."""
from __future__ import annotations

from ..edits import drop_sortie, visits
from ..engine import Operator


class Merge(Operator):
    def focuses(self, search):
        seen = visits(search.plan)
        return [(u, j, seen) for u, ss in search.plan.sorties.items() for j in range(len(ss) - 1)]

    def evaluate(self, search, focus):
        u, j, seen = focus
        plan = search.plan.edited((u,), orders=True)
        tasks, land, _ = plan.sorties[u][j]
        over = [land] if seen[land] == 1 and land not in search.always else []
        plan.sorties[u][j + 1][0] = tasks + over + plan.sorties[u][j + 1][0]
        drop_sortie(plan, u, j)
        return search.improving(plan)
