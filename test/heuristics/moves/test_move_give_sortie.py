"""GiveSortie (search/moves/give_sortie.py), by hand on the tiny line: an idle UAV takes a sortie."""
import pytest
from search_cases import agrees, ids, recharge, stop_search, line

from coroute_ros.heuristics.search.moves.give_sortie import GiveSortie


def test_an_idle_uav_takes_the_first_sortie():
    """uav0 flies a0 (0, 1 km) and a1 (0, -1 km) one after the other: 200 s + 100 s, twice: 600 s;
    uav1 stays. Given the first sortie, uav1 lands with uav0 at 200 s and waits its turn (uav0 first,
    by name): 400 s."""
    inst = line(aerial=((0.0, 1000.0), (0.0, -1000.0)), uavs=("uav0", "uav1"))
    r0 = recharge("g0", "ugv0")
    search = stop_search(inst, {"uav0": [{"visit": "a0"}, r0, {"visit": "a1"}, r0], "uav1": []},
                         {"ugv0": [recharge("g0", "uav0", "uav")] * 2})
    assert search.cur[0] == pytest.approx(600.0)
    op = GiveSortie()
    assert op.focuses(search)[:2] == [("uav0", 0, "uav1", False), ("uav0", 0, "uav1", True)]
    move = op.evaluate(search, ("uav0", 0, "uav1", False))
    assert ids(inst, search, move.plan) == {"uav0": [(["a1"], "g0")], "uav1": [(["a0"], "g0")]}
    assert move.timing == pytest.approx((400.0, 4000.0))
    agrees(inst, search, move)
