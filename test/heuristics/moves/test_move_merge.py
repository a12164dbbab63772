"""Merge (search/moves/merge.py), by hand on the tiny line: a sortie into the UAV's next one, in the
polish's plan and in the group search's stop plan alike."""
import pytest
from builders import tiny_instance
from search_cases import agrees, ids, plan_search, recharge, stop_search

from coroute_ros.heuristics.search.moves.merge import Merge

NORTH_SOUTH = ((0.0, 2000.0), (0.0, -2000.0))
D = 2000.0 * 2 ** 0.5  # g1 (2 km, 0) to a0 (0, 2 km) or a1 (0, -2 km)


def test_two_sorties_from_the_depot_become_one():
    """a0 (0, 2 km) and a1 (0, -2 km) flown apart, then g1: 3 x (400 s + 100 s) = 1500 s. The first two
    as one sortie (8 km, within the 10 km battery): 800 s + 100 s, then g1 and back, 400 s + 100 s:
    1400 s. The depot is landed at again, so nothing is flown over."""
    inst = tiny_instance(aerial=NORTH_SOUTH)
    r0 = recharge("g0", "ugv0")
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, r0, {"visit": "a1"}, r0, {"visit": "g1"}, r0]},
                         {"ugv0": [recharge("g0", "uav0", "uav")] * 3})
    assert search.cur[0] == pytest.approx(1500.0)
    op = Merge()
    assert op.focuses(search) == [("uav0", 0), ("uav0", 1)]
    before = ids(inst, search)
    move = op.evaluate(search, ("uav0", 0))
    assert move.timing == pytest.approx((1400.0, 12000.0))
    assert ids(inst, search, move.plan) == {"uav0": [(["a0", "a1"], "g0"), (["g1"], "g0")]}
    assert move.plan.orders == {"ugv0": [("uav0", 0), ("uav0", 1)]}
    assert ids(inst, search) == before  # evaluating leaves the plan as it was
    agrees(inst, search, move)
    op.apply(search, move)
    assert search.plan is move.plan and search.cur == move.timing


@pytest.mark.parametrize("search_of", [plan_search, stop_search])
def test_a_landing_that_is_its_points_only_visit_is_flown_over(search_of):
    """uav0 flies a0 and lands at g1 (the UGV there at 400 s: 482.8 s to 582.8 s), then a1 back to the
    depot (landing at 1065.7 s, the UGV back at 982.8 s): 1165.7 s. Merged, g1 is flown over (nothing
    else visits it): 2 km + 2 x 2828.4 m + 2 km = 9656.9 m, one recharge at the depot, 1065.7 s. In the
    stop plan, the stop at g1 then needs no landing."""
    inst = tiny_instance(aerial=NORTH_SOUTH)
    search = search_of(inst, {"uav0": [{"visit": "a0"}, recharge("g1", "ugv0"), {"visit": "a1"},
                                       recharge("g0", "ugv0")]},
                       {"ugv0": [recharge("g1", "uav0", "uav"), recharge("g0", "uav0", "uav")]})
    assert search.cur[0] == pytest.approx(2 * (2000.0 + D) / 10.0 + 200.0)
    move = Merge().evaluate(search, ("uav0", 0))
    assert ids(inst, search, move.plan) == {"uav0": [(["a0", "g1", "a1"], "g0")]}
    assert move.timing == pytest.approx(((4000.0 + 2 * D) / 10.0 + 100.0, 4000.0 + 2 * D))
    if move.plan.stops:
        assert [required for _, required in move.plan.stops["ugv0"]] == [False, False]
    agrees(inst, search, move)
