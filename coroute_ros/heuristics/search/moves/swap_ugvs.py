"""Two recharges on two UGVs trade UGVs, each taking the other's place in its order (a UAV pair
that swaps partners for a sortie; handing one over alone would make one UGV serve both)."""
from __future__ import annotations

from ..engine import Operator


def traded(plan, g, i, g2, k):
    """A copy of `plan` with the i-th recharge of UGV g and the k-th of UGV g2 trading UGVs and places."""
    (u, j), (u2, j2) = plan.orders[g][i], plan.orders[g2][k]
    out = plan.edited((u, u2), orders=True)
    out.orders[g][i], out.orders[g2][k] = (u2, j2), (u, j)
    out.sorties[u][j][2], out.sorties[u2][j2][2] = g2, g
    return out


class SwapUgvs(Operator):
    def focuses(self, search):
        ugvs = list(search.plan.orders)
        return [(g, g2) for a, g in enumerate(ugvs) for g2 in ugvs[a + 1:]]

    def evaluate(self, search, focus):
        g, g2 = focus
        plan, best = search.plan, None
        for i in range(len(plan.orders[g])):
            if search.out_of_time():
                return None
            best = search.best((traded(plan, g, i, g2, k) for k in range(len(plan.orders[g2]))), best)
        return best
