"""MoveStop (search/moves/move_stop.py), by hand on the tiny line: the stop moves to the point its
sortie flew over."""
import pytest
from builders import tiny_instance
from search_cases import agrees, ids, recharge, stop_search

from coroute_ros.heuristics.search.moves.move_stop import MoveStop

A0 = (2000.0 ** 2 + 1000.0 ** 2) ** 0.5  # g0 to a0 (2 km, 1 km)


def test_the_stop_moves_to_a_point_flown_over():
    """uav0 flies a0 (2 km, 1 km), over g1, back to the depot: 5236.1 m, 523.6 s + 100 s. With the stop
    at g1 (the UGV there at 400 s), g1 needs no fly-over: 3236.1 m, landing at 323.6 s: 500 s."""
    inst = tiny_instance(aerial=((2000.0, 1000.0),))
    search = stop_search(inst, {"uav0": [{"visit": "a0"}, {"visit": "g1"}, recharge("g0", "ugv0")]},
                         {"ugv0": [recharge("g0", "uav0", "uav")]})
    assert search.cur[0] == pytest.approx((A0 + 3000.0) / 10.0 + 100.0)
    assert MoveStop().focuses(search) == [0]
    move = MoveStop().evaluate(search, 0)
    assert ids(inst, search, move.plan) == {"uav0": [(["a0"], "g1")]}
    assert move.plan.stops == {"ugv0": [[inst.index("g1"), True]]}
    assert move.timing == pytest.approx((500.0, A0 + 1000.0))
    agrees(inst, search, move)
