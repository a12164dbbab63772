"""SwapTasks (search/moves/swap_tasks.py), the move added as one module: by hand on the tiny line,
then as one more operator of the polish's descent."""
import time

import numpy as np
import pytest
from search_cases import agrees, ids, line, plan_search, recharge

from coroute_ros.heuristics.plan_forms import read_plan
from coroute_ros.heuristics.polish import MOVES, TIDY, sortie_search
from coroute_ros.heuristics.search.engine import Move, descend
from coroute_ros.heuristics.search.moves.swap_tasks import SwapTasks
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate


def test_the_two_uavs_trade_a_north_and_a_south_task():
    """uav0 flies n0 (0, 2 km) and s0 (0, -2 km): 8 km, 800 s + 100 s; uav1 n1 (0, 1 km) and s1
    (0, -1 km): 4 km, 500 s, each on its own UGV. Swapping n0 with s1 (or s0 with n1: the same 4 km
    saved, the first in sortie order is timed first) leaves each UAV one side: 4 km each, 500 s."""
    inst = line(((0.0, 2000.0), (0.0, -2000.0), (0.0, 1000.0), (0.0, -1000.0)), uavs=("uav0", "uav1"),
                ugvs=("ugv0", "ugv1"))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, {"visit": "a1"}, recharge("g0", "ugv0")],
                                "uav1": [{"visit": "a2"}, {"visit": "a3"}, recharge("g0", "ugv1")]},
                         {"ugv0": [recharge("g0", "uav0", "uav")], "ugv1": [recharge("g0", "uav1", "uav")]})
    assert search.cur == pytest.approx((900.0, 12000.0))
    op = SwapTasks()
    assert op.focuses(search) == [("uav0", "uav1")]
    move = op.evaluate(search, ("uav0", "uav1"))
    assert ids(inst, search, move.plan) == {"uav0": [(["a3", "a1"], "g0")], "uav1": [(["a2", "a0"], "g0")]}
    assert move.timing == pytest.approx((500.0, 8000.0))
    agrees(inst, search, move)
    op.apply(search, move)
    assert op.evaluate(search, ("uav0", "uav1")) is None  # nothing better left to swap


def test_it_is_one_more_operator_of_the_descent():
    """The polish's moves and the new one, last, descend together: the new one is first tried where
    the others stop, so the result is never worse than theirs alone from the same start; its timing
    is the simulator's."""
    for seed in range(3):
        inst = generate(15, 5, 2, 2, seed=900 + seed)
        form = read_plan(inst, plan_greedy_construct(inst))
        alone, both = (sortie_search(inst, form, np.random.default_rng(0), time.perf_counter() + 60.0)
                       for _ in range(2))
        descend(alone, MOVES, TIDY)
        descend(both, MOVES + (SwapTasks(),), TIDY)
        assert both.cur[0] <= alone.cur[0] + 1e-3  # it starts where the others stop: at their local optimum
        agrees(inst, both, Move(both.cur, both.plan))
