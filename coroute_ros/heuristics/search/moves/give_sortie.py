"""Give a whole sortie to another UAV of the group at the same stop, before or after its own
sorties there (a stop plan's move)."""
from __future__ import annotations

from ..edits import stop_block
from ..engine import Operator


class GiveSortie(Operator):
    def focuses(self, search):
        uavs = search.timer.uavs
        return [(u, j, u2, last) for u, j in search.timer.sortie_order(search.plan) for u2 in uavs if u2 != u
                for last in (False, True)]

    def evaluate(self, search, focus):
        u, j, u2, last = focus
        plan = search.plan.edited((u, u2))
        s = plan.sorties[u].pop(j)
        plan.sorties[u2].insert(stop_block(plan.sorties[u2], s[2])[last], s)
        return search.improving(plan)
