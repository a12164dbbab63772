"""SwapUgvs (search/moves/swap_ugvs.py): two recharges on two UGVs trade UGVs and places."""
import time

import numpy as np
import pytest
from search_cases import agrees

from coroute_ros.heuristics.pair_split import pair_plan
from coroute_ros.heuristics.plan_forms import read_plan
from coroute_ros.heuristics.polish import sortie_search
from coroute_ros.heuristics.search.engine import run
from coroute_ros.heuristics.search.moves.swap_ugvs import SwapUgvs, traded
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate


def test_two_recharges_trade_ugvs_back():
    """A plan whose UAVs each keep one UGV (the pair search's), and the same plan crossed: the last
    recharges of uav0 and uav1 trade UGVs, each taking the other's place. From the slower of the
    two, trading back to the other is among the move's candidates: it finds a trade, ends no later
    than the other, and the plan stays feasible."""
    for seed in (2, 3):
        inst = generate(15, 5, 2, 2, seed=seed)
        # converged by patience, not cut by the clock: the same plan on any machine
        paired = read_plan(inst, pair_plan(inst, plan_greedy_construct(inst), time.perf_counter() + 60.0,
                                           patience=(5, 1)))
        crossed = traded(paired, "ugv0", len(paired.orders["ugv0"]) - 1, "ugv1", len(paired.orders["ugv1"]) - 1)
        timer = sortie_search(inst, paired, np.random.default_rng(0)).timer
        slow, fast = sorted((paired, crossed), key=timer.evaluate, reverse=True)
        target = timer.evaluate(fast)
        assert timer.evaluate(slow)[0] > target[0] + 1.0  # the trade matters here
        search = sortie_search(inst, slow, np.random.default_rng(0))
        assert SwapUgvs().focuses(search) == [("ugv0", "ugv1")]
        move = SwapUgvs().evaluate(search, ("ugv0", "ugv1"))
        assert move.timing <= target
        agrees(inst, search, move)
        assert run(SwapUgvs(), search) and search.cur == pytest.approx(move.timing)
