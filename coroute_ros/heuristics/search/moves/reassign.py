"""Hand one recharge to another UGV, at the best place in its order."""
from __future__ import annotations

from ..engine import Operator


def handed_over(plan, g, i, g2, k):
    """A copy of `plan` with the i-th recharge of UGV g moved to place k of UGV g2."""
    u, j = plan.orders[g][i]
    out = plan.edited((u,), orders=True)
    out.orders[g].pop(i)
    out.orders[g2].insert(k, (u, j))
    out.sorties[u][j][2] = g2
    return out


class Reassign(Operator):
    def focuses(self, search):
        orders = search.plan.orders
        if len(orders) < 2:
            return []
        return [(g, i, g2) for g, order in orders.items() for i in range(len(order)) for g2 in orders if g2 != g]

    def evaluate(self, search, focus):
        g, i, g2 = focus
        plan = search.plan
        return search.best(handed_over(plan, g, i, g2, k) for k in range(len(plan.orders[g2]) + 1))
