"""MoveLanding (search/moves/move_landing.py), by hand on the tiny line: land where the UGV gets
sooner than the UAV flies back."""
import pytest
from builders import tiny_instance
from search_cases import agrees, ids, plan_search, recharge

from coroute_ros.heuristics.search.moves.move_landing import MoveLanding


def test_landing_at_the_far_ground_point():
    """a0 (2 km, 1 km), over g1, back to the depot: 5236.1 m, 523.6 s + 100 s. Landing at g1 instead
    (no longer flown over): 3236.1 m (323.6 s), the UGV there at 400 s: 500 s. The depot is where the
    mission starts: it needs no fly-over."""
    inst = tiny_instance(aerial=((2000.0, 1000.0),))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, {"visit": "g1"}, recharge("g0", "ugv0")]},
                         {"ugv0": [recharge("g0", "uav0", "uav")]})
    assert search.cur[0] == pytest.approx((5e6 ** 0.5 + 3000.0) / 10.0 + 100.0)
    op = MoveLanding()
    assert op.focuses(search) == [("uav0", 0)]
    move = op.evaluate(search, ("uav0", 0))
    assert ids(inst, search, move.plan) == {"uav0": [(["a0"], "g1")]}
    assert move.timing == pytest.approx((500.0, 5e6 ** 0.5 + 1000.0))
    agrees(inst, search, move)


def test_a_landing_that_must_be_flown_over_elsewhere_costs_too_much():
    """a0 (1 km, 1 km) to g1: 282.8 s, the UGV there at 400 s: 500 s. At the depot instead, g1 (visited
    by nothing else) must be flown over: 4828.4 m, 582.8 s: no better landing."""
    inst = tiny_instance(aerial=((1000.0, 1000.0),))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, recharge("g1", "ugv0")]},
                         {"ugv0": [recharge("g1", "uav0", "uav")]})
    assert search.cur[0] == pytest.approx(500.0)
    assert MoveLanding().evaluate(search, ("uav0", 0)) is None
