"""Swap two consecutive recharges of a UGV."""
from __future__ import annotations

from ..engine import Operator


class Reorder(Operator):
    def focuses(self, search):
        return [(g, i) for g, order in search.plan.orders.items() for i in range(len(order) - 1)]

    def evaluate(self, search, focus):
        g, i = focus
        plan = search.plan.edited(orders=True)
        o = plan.orders[g]
        o[i], o[i + 1] = o[i + 1], o[i]
        return search.improving(plan)
