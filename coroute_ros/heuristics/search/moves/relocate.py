"""Relocate a task to the first improving of its cheapest places in a sortie (any UAV, any UGV;
with `same_sortie`, also elsewhere in its own). As a sweep (the polish's), one pass goes over every
task in random order, going on after an improvement (that costs less than starting the descent
again); else (the group search's) a pass goes over every task's place and ends at the first."""
from __future__ import annotations

import numpy as np

from ..edits import MAX_TARGETS, insert_costs, locate, spare_m
from ..engine import Operator


class Relocate(Operator):
    def __init__(self, sweep: bool = True, same_sortie: bool = False):
        self.sweep, self.same_sortie = sweep, same_sortie

    def focuses(self, search):
        plan = search.plan
        places = [(u, j, i) for u, j in search.timer.sortie_order(plan) for i in range(len(plan.sorties[u][j][0]))]
        if self.sweep:  # the sweep finds each task where earlier moves left it
            places = [plan.sorties[u][j][0][i] for u, j, i in places]
        return [places[k] for k in search.rng.permutation(len(places))]

    def evaluate(self, search, focus):
        plan, fly, view = search.plan, search.timer.fly, search.timer
        u, j, i = locate(plan, focus) if self.sweep else focus
        task = plan.sorties[u][j][0][i]
        spare, rank = spare_m(search), view.ranker(plan)
        cands = []
        for u2, j2 in view.sortie_order(plan):
            tasks, land, _ = plan.sorties[u2][j2]
            same = (u2, j2) == (u, j)
            if same and not self.same_sortie:
                continue
            delta = insert_costs(fly, search.start(plan, u2, j2), tasks[:i] + tasks[i + 1:] if same else tasks, land,
                                 task)
            k = int(np.argmin(delta))
            if same or delta[k] <= spare[u2][j2]:  # else the battery cannot take it: not worth timing
                cands.append((float(delta[k]), rank(u2, j2), u2, j2, k))
        cands.sort()

        def options():
            for _, _, u2, j2, k in cands[:MAX_TARGETS]:
                if (u2, j2, k) == (u, j, i):
                    continue
                moved = plan.edited((u, u2))
                del moved.sorties[u][j][0][i]
                moved.sorties[u2][j2][0].insert(k, task)
                if not moved.sorties[u][j][0] and not view.only_visit(search, u, j):
                    dropped = moved.edited((u,), orders=True)
                    view.drop(dropped, u, j)  # the emptied sortie goes, with its recharge
                    yield dropped
                yield moved
        return search.first(options())
