"""Move two consecutive tasks together to the cheapest place in another sortie (either way round)."""
from __future__ import annotations

import numpy as np

from ..edits import MAX_TARGETS
from ..engine import Operator


class MovePair(Operator):
    def focuses(self, search):
        plan = search.plan
        pairs = [(u, j, i) for u, ss in plan.sorties.items() for j, s in enumerate(ss) for i in range(len(s[0]) - 1)]
        return [pairs[idx] for idx in search.rng.permutation(len(pairs))]

    def evaluate(self, search, focus):
        u, j, i = focus
        plan, fly = search.plan, search.timer.fly
        a, b = plan.sorties[u][j][0][i:i + 2]
        cands = []
        for u2, ss in plan.sorties.items():
            for j2, s in enumerate(ss):
                if (u2, j2) == (u, j):
                    continue
                path = [search.start(plan, u2, j2)] + s[0] + [s[1]]
                x, y = np.array(path[:-1]), np.array(path[1:])
                for p, q in ((a, b), (b, a)):
                    delta = fly[x, p] + fly[p, q] + fly[q, y] - fly[x, y]
                    k = int(np.argmin(delta))
                    cands.append((float(delta[k]), u2, j2, k, p, q))
        cands.sort()

        def moved(u2, j2, k, p, q):
            out = plan.edited((u, u2))
            del out.sorties[u][j][0][i:i + 2]
            out.sorties[u2][j2][0][k:k] = [p, q]
            return out
        return search.first(moved(*c[1:]) for c in cands[:MAX_TARGETS])
