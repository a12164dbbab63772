"""The polish's perturbation: ruin and recreate. A random flown task and the tasks flown nearest it
leave their sorties together, then each goes back, in random order, to the place the timer likes
best among its cheapest places by flight detour; a sortie left empty goes with its recharge unless
its landing is its point's only visit. Freeing a whole neighbourhood at once lets the tasks of
several sorties trade places, which single relocations reach only through worse plans."""
from __future__ import annotations

import numpy as np

from ..edits import MAX_TARGETS, insert_costs
from ..engine import Move


class RuinRecreate:
    """`kick(search, moves)`: ruin `moves` x `per_move` tasks (at least 2) and recreate them; True
    when the recreated plan is feasible (it is then the search's plan, better or not). For plans
    with recharge orders (PlanTimer's)."""

    def __init__(self, per_move: int = 2):
        self.per_move = per_move

    def __call__(self, search, moves: int) -> bool:
        rng, fly, timer = search.rng, search.timer.fly, search.timer
        plan = search.plan.edited(tuple(search.plan.sorties), orders=True)
        flown = [k for ss in plan.sorties.values() for s in ss for k in s[0]]
        if len(flown) < 2:
            return False
        seed = flown[int(rng.integers(len(flown)))]
        ruined = [flown[i] for i in np.argsort(fly[seed, flown], kind="stable")[:max(2, moves * self.per_move)]]
        gone = set(ruined)
        for ss in plan.sorties.values():
            for s in ss:
                s[0] = [k for k in s[0] if k not in gone]
        for task in (ruined[i] for i in rng.permutation(len(ruined))):
            cands = sorted(self._cheapest(search, plan, task))[:MAX_TARGETS]
            best = None
            for _, u, j, k in cands:
                trial = plan.edited((u,))
                trial.sorties[u][j][0].insert(k, task)
                got = timer.evaluate(trial)
                if got is not None and (best is None or got < best[0]):
                    best = (got, trial)
            if best is None:
                return False
            res, plan = best
        for u in list(plan.sorties):
            for j in reversed(range(len(plan.sorties[u]))):
                if plan.sorties[u][j][0] or timer.only_visit(search, u, j, plan):
                    continue
                trial = plan.edited((u,), orders=True)
                timer.drop(trial, u, j)
                got = timer.evaluate(trial)  # None: the next sortie's battery does not last, or a UAV must land
                if got is not None:
                    plan, res = trial, got
        search.take(Move(res, plan))
        return True

    @staticmethod
    def _cheapest(search, plan, task):
        """(detour, uav, sortie, place) of `task`'s cheapest place in every sortie."""
        for u, j in search.timer.sortie_order(plan):
            tasks, land, _ = plan.sorties[u][j]
            delta = insert_costs(search.timer.fly, search.start(plan, u, j), tasks, land, task)
            k = int(np.argmin(delta))
            yield float(delta[k]), u, j, k
