"""Let a sortie end at the neighbouring stop instead: first there at the next stop, last at the
previous one (it then spans two subproblems; a stop plan's move)."""
from __future__ import annotations

from ..edits import stop_block
from ..engine import Operator


class ShiftStop(Operator):
    def focuses(self, search):
        plan = search.plan
        count = len(plan.stops[search.timer.ugv])
        return [(u, j, k2) for u, j in search.timer.sortie_order(plan) for k2 in (plan.sorties[u][j][2] + 1,
                                                                                  plan.sorties[u][j][2] - 1)
                if 0 <= k2 < count]

    def evaluate(self, search, focus):
        u, j, k2 = focus
        plan = search.plan.edited((u,))
        s = plan.sorties[u].pop(j)
        later = k2 > s[2]
        s[1], s[2] = plan.stops[search.timer.ugv][k2][0], k2
        plan.sorties[u].insert(stop_block(plan.sorties[u], k2)[0 if later else 1], s)
        return search.improving(plan)
