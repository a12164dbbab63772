"""The iterated search's perturbation: a few random relocations (each task to its cheapest place
in a random sortie) that keep the plan feasible, better or not."""
from __future__ import annotations

from ..edits import cheapest_insert
from ..engine import Move


def kick(search, moves: int) -> bool:
    """Make `moves` random feasible relocations (at most 10 x as many tries); True if any."""
    rng, done = search.rng, 0
    for _ in range(moves * 10):
        if done >= moves:
            break
        sorties = search.plan.sorties
        full = [(u, j) for u, ss in sorties.items() for j, s in enumerate(ss) if s[0]]
        every = [(u, j) for u, ss in sorties.items() for j in range(len(ss))]
        if not full or len(every) < 2:
            return False
        u, j = full[int(rng.integers(len(full)))]
        u2, j2 = every[int(rng.integers(len(every)))]
        plan = search.plan.edited((u, u2))
        task = plan.sorties[u][j][0].pop(int(rng.integers(len(plan.sorties[u][j][0]))))
        tasks, land, _ = plan.sorties[u2][j2]
        plan.sorties[u2][j2][0] = cheapest_insert(search.timer.fly, search.start(plan, u2, j2), tasks, land, task)
        res = search.timer.evaluate(plan)
        if res is not None:
            search.take(Move(res, plan))
            done += 1
    return done > 0
