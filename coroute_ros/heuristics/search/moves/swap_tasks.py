"""Swap two tasks between sorties of two different UAVs: the swaps that shorten the two sorties
most (and that both batteries can take) are timed, best first, until one improves."""
from __future__ import annotations

from ..edits import MAX_TARGETS, spare_m
from ..engine import Operator


def _swap_cost(fly, path: list, m: int, task: int) -> float:
    """Metres added by flying `task` instead of path[m]."""
    a, b = path[m - 1], path[m + 1]
    return fly[a, task] + fly[task, b] - fly[a, path[m]] - fly[path[m], b]


class SwapTasks(Operator):
    def focuses(self, search):
        uavs = list(search.plan.sorties)
        return [(u, u2) for a, u in enumerate(uavs) for u2 in uavs[a + 1:]]

    def evaluate(self, search, focus):
        u, u2 = focus
        plan, fly, spare = search.plan, search.timer.fly, spare_m(search)
        cands = []
        for j, (tasks, land, _) in enumerate(plan.sorties[u]):
            path = [search.start(plan, u, j)] + tasks + [land]
            for j2, (tasks2, land2, _) in enumerate(plan.sorties[u2]):
                path2 = [search.start(plan, u2, j2)] + tasks2 + [land2]
                for i, a in enumerate(tasks):
                    for i2, b in enumerate(tasks2):
                        d, d2 = _swap_cost(fly, path, i + 1, b), _swap_cost(fly, path2, i2 + 1, a)
                        if d <= spare[u][j] and d2 <= spare[u2][j2]:
                            cands.append((float(d + d2), j, i, j2, i2))
        cands.sort()

        def swapped(j, i, j2, i2):
            out = plan.edited((u, u2))
            s, s2 = out.sorties[u][j][0], out.sorties[u2][j2][0]
            s[i], s2[i2] = s2[i2], s[i]
            return out
        return search.first(swapped(*c[1:]) for c in cands[:MAX_TARGETS])
