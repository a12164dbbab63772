"""Relocate a task to the first improving of its cheapest places in another sortie (any UAV, any
UGV). One pass sweeps every task in random order: going on after an improvement costs less than
starting the descent again."""
from __future__ import annotations

import numpy as np

from ..edits import MAX_TARGETS, drop_sortie, insert_costs, locate, spare_m, visits
from ..engine import Operator


class Relocate(Operator):
    sweep = True

    def focuses(self, search):
        tasks = [t for ss in search.plan.sorties.values() for s in ss for t in s[0]]
        return [tasks[i] for i in search.rng.permutation(len(tasks))]

    def evaluate(self, search, task):
        plan, fly = search.plan, search.timer.fly
        u, j, i = locate(plan, task)
        spare = spare_m(search)
        cands = []
        for u2, ss in plan.sorties.items():
            for j2, (tasks, land, _) in enumerate(ss):
                if (u2, j2) == (u, j):
                    continue
                delta = insert_costs(fly, search.start(plan, u2, j2), tasks, land, task)
                k = int(np.argmin(delta))
                if delta[k] <= spare[u2][j2]:  # else the battery cannot take it: not worth timing
                    cands.append((float(delta[k]), u2, j2, k))
        cands.sort()
        seen = search.memo("visits", visits)
        for _, u2, j2, k in cands[:MAX_TARGETS]:
            moved = plan.edited((u, u2))
            del moved.sorties[u][j][0][i]
            moved.sorties[u2][j2][0].insert(k, task)
            src = moved.sorties[u][j]
            if not src[0] and (seen[src[1]] > 1 or src[1] in search.always):
                dropped = moved.edited((u,), orders=True)
                drop_sortie(dropped, u, j)  # the emptied sortie goes, with its recharge
                move = search.improving(dropped)
                if move is not None:
                    return move
            move = search.improving(moved)
            if move is not None:
                return move
        return None
