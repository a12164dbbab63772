"""Reorder (search/moves/reorder.py), by hand on the tiny line: the UGV serves the UAV that lands
first first."""
import pytest
from search_cases import agrees, plan_search, recharge, line

from coroute_ros.heuristics.search.moves.reorder import Reorder


def test_the_early_lander_goes_first():
    """uav0 flies to a0 (0, 3 km) and back (landing at 600 s), uav1 to a1 (0, 100 m) and back (20 s);
    the UGV serves uav0 first (600 s to 700 s), so uav1 waits: 800 s. Swapped: uav1 from 20 s to 120 s,
    uav0 from 600 s: 700 s."""
    inst = line(aerial=((0.0, 3000.0), (0.0, 100.0)), uavs=("uav0", "uav1"))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, recharge("g0", "ugv0")],
                                "uav1": [{"visit": "a1"}, recharge("g0", "ugv0")]},
                         {"ugv0": [recharge("g0", "uav0", "uav"), recharge("g0", "uav1", "uav")]})
    assert search.cur[0] == pytest.approx(800.0)
    op = Reorder()
    assert op.focuses(search) == [("ugv0", 0)]
    move = op.evaluate(search, ("ugv0", 0))
    assert move.plan.orders == {"ugv0": [("uav1", 0), ("uav0", 0)]}
    assert all(move.plan.sorties[u] is search.plan.sorties[u] for u in ("uav0", "uav1"))  # shared, not copied
    assert move.timing == pytest.approx((700.0, 6200.0))
    agrees(inst, search, move)
