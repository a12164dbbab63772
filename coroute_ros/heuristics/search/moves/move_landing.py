"""Land at another ground point (the UGV drives there instead): the new point is no longer flown
over, the old one is, where nothing else visits it."""
from __future__ import annotations

from ..edits import cheapest_insert, visits
from ..engine import Operator


class MoveLanding(Operator):
    def focuses(self, search):
        return search.timer.sortie_order(search.plan)

    def evaluate(self, search, focus):
        u, j = focus
        seen = search.memo("visits", visits)
        old = search.plan.sorties[u][j][1]

        def landed(p):
            plan = search.plan.copy()
            for w in plan.sorties.values():  # p is now visited by the landing
                for s in w:
                    if p in s[0] and seen[p] == 1:
                        s[0].remove(p)
            plan.sorties[u][j][1] = p
            if seen[old] == 1 and old not in search.always:
                tasks = plan.sorties[u][j][0]
                plan.sorties[u][j][0] = cheapest_insert(search.timer.fly, search.start(plan, u, j), tasks, p, old)
            return plan
        return search.first(landed(p) for p in search.timer.ground if p != old)
