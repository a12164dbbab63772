"""DropEmpty (search/moves/drop_empty.py), by hand on the tiny line: a recharge that flies nothing
goes, unless its stop must keep a landing."""
import pytest
from builders import tiny_instance
from search_cases import agrees, ids, recharge, stop_search, line

from coroute_ros.heuristics.search.moves.drop_empty import DropEmpty


def test_a_second_recharge_at_the_depot_goes():
    """a0 (0, 1 km) and back: 200 s + 100 s; recharged again at once: 400 s. Without it: 300 s."""
    inst = line(aerial=((0.0, 1000.0),))
    search = stop_search(inst, {"uav0": [{"visit": "a0"}, recharge("g0", "ugv0"), recharge("g0", "ugv0")]},
                         {"ugv0": [recharge("g0", "uav0", "uav")] * 2})
    assert search.cur[0] == pytest.approx(400.0)
    assert DropEmpty().focuses(search) == [("uav0", 1)]
    move = DropEmpty().evaluate(search, ("uav0", 1))
    assert ids(inst, search, move.plan) == {"uav0": [(["a0"], "g0")]} and move.timing == pytest.approx((300.0, 2000.0))
    agrees(inst, search, move)


def test_the_only_landing_at_a_stop_that_must_keep_one_stays():
    """The empty sortie hops to g1, which nothing else visits: without it g1 is never visited."""
    inst = tiny_instance(aerial=((0.0, 1000.0),))
    search = stop_search(inst, {"uav0": [{"visit": "a0"}, recharge("g0", "ugv0"), recharge("g1", "ugv0")]},
                         {"ugv0": [recharge("g0", "uav0", "uav"), recharge("g1", "uav0", "uav")]})
    assert [required for _, required in search.plan.stops["ugv0"]] == [False, True]
    assert DropEmpty().evaluate(search, ("uav0", 1)) is None
