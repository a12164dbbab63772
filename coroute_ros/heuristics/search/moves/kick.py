"""The iterated search's perturbation: a few random relocations (each a random task to its cheapest
place in a random sortie) that keep the plan feasible, better or not."""
from __future__ import annotations

from ..edits import cheapest_insert
from ..engine import Move


class Kick:
    """`kick(search, moves)`: make that many random feasible relocations (at most 10 x as many
    tries); True if any. `task_first`: draw the task's place before the target sortie (the group
    search's order of draws) rather than after (the polish's)."""

    def __init__(self, task_first: bool = False):
        self.task_first = task_first

    def __call__(self, search, moves: int) -> bool:
        rng, done = search.rng, 0
        for _ in range(moves * 10):
            if done >= moves:
                break
            sorties = search.plan.sorties
            every = search.timer.sortie_order(search.plan)
            full = [(u, j) for u, j in every if sorties[u][j][0]]
            if not full or len(every) < 2:
                return False
            u, j = full[int(rng.integers(len(full)))]
            i = int(rng.integers(len(sorties[u][j][0]))) if self.task_first else None
            u2, j2 = every[int(rng.integers(len(every)))]
            plan = search.plan.edited((u, u2))
            task = plan.sorties[u][j][0].pop(int(rng.integers(len(sorties[u][j][0]))) if i is None else i)
            tasks, land, _ = plan.sorties[u2][j2]
            plan.sorties[u2][j2][0] = cheapest_insert(search.timer.fly, search.start(plan, u2, j2), tasks, land, task)
            res = search.timer.evaluate(plan)
            if res is not None:
                search.take(Move(res, plan))
                done += 1
        return done > 0
