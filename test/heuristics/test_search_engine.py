"""The search engine (heuristics/search/engine.py) on a toy plan that is just its mission time: a
pass ends at its first improvement unless it sweeps, the descent goes on until no operator
improves, the deadline stops a pass, and the iterated search keeps the best within its rounds and
its patience."""
import time

import numpy as np

from coroute_ros.heuristics.search.engine import Move, Operator, Search, descend, improves, iterate, run


class Toy:
    def __init__(self, t):
        self.t = t

    def copy(self):
        return Toy(self.t)


class ToyTimer:
    def evaluate(self, plan):
        return plan.t, 0.0


class Shorten(Operator):
    """Focus d: the plan d seconds shorter, down to `floor`."""

    def __init__(self, steps, floor=0.0, sweep=False):
        self.steps, self.floor, self.sweep = steps, floor, sweep

    def focuses(self, search):
        return list(self.steps)

    def evaluate(self, search, d):
        t = search.plan.t - d
        return search.improving(Toy(t)) if t >= self.floor else None


def toy(t=10.0, deadline=float("inf")):
    return Search(Toy(t), ToyTimer(), np.random.default_rng(0), deadline)


def test_a_pass_ends_at_its_first_improvement_unless_it_sweeps():
    search = toy()
    assert run(Shorten([1.0, 2.0]), search) and search.cur == (9.0, 0.0)
    search = toy()
    assert run(Shorten([1.0, 2.0], sweep=True), search) and search.cur == (7.0, 0.0)
    assert not run(Shorten([20.0]), search) and search.cur == (7.0, 0.0)


def test_the_descent_goes_on_until_no_operator_improves():
    search = toy()
    descend(search, [Shorten([5.0], floor=4.0), Shorten([1.0], floor=2.0)])
    assert search.cur == (2.0, 0.0)  # 10 -> 5 by the first, then the second down to 2 (the first: 5 -> 0 < 4)


def test_the_deadline_stops_a_pass():
    search = toy(deadline=time.perf_counter() - 1.0)
    assert not run(Shorten([1.0]), search) and search.cur == (10.0, 0.0)


def test_the_iterated_search_keeps_the_best_within_rounds_and_patience():
    kicks = []

    def kick(search, moves):  # a worse plan each time: nothing better is ever found
        kicks.append(moves)
        search.take(Move((search.plan.t + 3.0, 0.0), Toy(search.plan.t + 3.0)))
        return True

    best = iterate(toy(), [Shorten([1.0], floor=8.0)], kick, rounds=4)
    assert best.timing == (8.0, 0.0) and len(kicks) == 4 and all(2 <= m <= 4 for m in kicks)
    kicks.clear()
    iterate(toy(), [Shorten([1.0], floor=8.0)], kick, patience=2)
    assert len(kicks) == 2


def test_improves_is_sooner_or_as_soon_and_shorter():
    assert improves((9.0, 5.0), (10.0, 1.0)) and improves((10.0, 4.0), (10.0, 5.0))
    assert not improves((10.0, 5.0), (10.0, 5.0)) and not improves(None, (10.0, 5.0))
