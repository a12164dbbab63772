"""Swap two tasks of different sorties, each task with one of its nearest."""
from __future__ import annotations

import numpy as np

from ..engine import Operator

NEAR = 5  # nearest tasks a task may swap with


class Exchange(Operator):
    def focuses(self, search):
        plan = search.plan
        where = {t: (u, j, i) for u, ss in plan.sorties.items() for j, s in enumerate(ss) for i, t in enumerate(s[0])}
        tasks = list(where)
        if len(tasks) < 2:
            return []
        arr = np.array(tasks)
        return [(tasks[a], where, arr) for a in search.rng.permutation(len(tasks))]

    def evaluate(self, search, focus):
        t1, where, arr = focus
        u1, j1, i1 = where[t1]

        def swapped():
            for t2 in arr[np.argsort(search.timer.fly[t1, arr])[1:NEAR + 1]].tolist():
                u2, j2, i2 = where[t2]
                if (u1, j1) != (u2, j2):
                    plan = search.plan.edited((u1, u2))
                    plan.sorties[u1][j1][0][i1], plan.sorties[u2][j2][0][i2] = t2, t1
                    yield plan
        return search.first(swapped())
