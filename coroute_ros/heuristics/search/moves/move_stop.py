"""Move a refuel stop to another ground point: every landing there goes with it, the new point is
no longer flown over, and the old one is, by the stop's first landing, when the stop had to keep
one (a stop plan's move)."""
from __future__ import annotations

from ..edits import cheapest_insert
from ..engine import Operator


class MoveStop(Operator):
    def focuses(self, search):
        plan, ugv = search.plan, search.timer.ugv
        landing = {s[2] for ss in plan.sorties.values() for s in ss}
        return [k for k in range(len(plan.stops[ugv])) if k in landing]

    def evaluate(self, search, k):
        view, plan = search.timer, search.plan
        old, required = plan.stops[view.ugv][k]
        u0, j0 = next((u, j) for u, j in view.sortie_order(plan) if plan.sorties[u][j][2] == k)
        start = search.start(plan, u0, j0)

        def moved(p):
            out = plan.edited(view.uavs)
            for ss in out.sorties.values():
                for s in ss:
                    if p in s[0]:  # p is now visited by the landing: no need to fly over it
                        s[0].remove(p)
                    if s[2] == k:
                        s[1] = p
            if required:
                out.sorties[u0][j0][0] = cheapest_insert(view.fly, start, out.sorties[u0][j0][0], p, old)
            out.stops[view.ugv][k] = [p, True]
            return out
        return search.first(moved(p) for p in view.ground if p != old)
