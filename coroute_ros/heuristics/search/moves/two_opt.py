"""Shorten every sortie by reversing stretches of its tasks (2-opt). A shorter flight never lands
later, so the move is taken without asking whether it improves."""
from __future__ import annotations

from ..engine import Move, Operator


def two_opted(fly, path: list) -> bool:
    """Reverse improving stretches of `path` (in place, its ends kept) until none is left; True if any."""
    n, improved, better = len(path), False, True
    while better:
        better = False
        for a in range(n - 3):
            for b in range(a + 2, n - 1):
                d = fly[path[a], path[b]] + fly[path[a + 1], path[b + 1]] - fly[path[a], path[a + 1]] \
                    - fly[path[b], path[b + 1]]
                if d < -1e-6:
                    path[a + 1:b + 1] = path[a + 1:b + 1][::-1]
                    better = improved = True
    return improved


class TwoOpt(Operator):
    def focuses(self, search):
        return [None]

    def evaluate(self, search, _):
        plan, changed = search.plan, {}
        for u, ss in plan.sorties.items():
            for j, (tasks, land, _) in enumerate(ss):
                path = [search.start(plan, u, j)] + tasks + [land]
                if two_opted(search.timer.fly, path):
                    changed.setdefault(u, [[list(t), land, g] for t, land, g in ss])[j][0] = path[1:-1]
        if not changed:
            return None
        out = plan.edited()
        out.sorties.update(changed)
        return Move(search.timer.evaluate(out), out)
