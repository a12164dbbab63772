"""MovePair (search/moves/move_pair.py), by hand on the tiny line: two tasks in a row join
another sortie together."""
import pytest
from search_cases import agrees, ids, plan_search, recharge, line

from coroute_ros.heuristics.search.moves.move_pair import MovePair


def test_two_tasks_in_a_row_join_the_other_sortie_on_its_way():
    """n1, n2, n3 at 2, 2.1 and 2.2 km north: [n1, n2] (4.2 km, 420 s + 100 s) then [n3] (4.4 km,
    440 s + 100 s): 1060 s. n1 and n2 fly on the way to n3 at no cost (the cheapest place, first):
    the first sortie is left empty (0 s + 100 s), the second 4.4 km: 640 s."""
    inst = line(aerial=((0.0, 2000.0), (0.0, 2100.0), (0.0, 2200.0)))
    r0 = recharge("g0", "ugv0")
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, {"visit": "a1"}, r0, {"visit": "a2"}, r0]},
                         {"ugv0": [recharge("g0", "uav0", "uav")] * 2})
    assert search.cur == pytest.approx((1060.0, 8600.0))
    op = MovePair()
    assert op.focuses(search) == [("uav0", 0, 0)]
    move = op.evaluate(search, ("uav0", 0, 0))
    assert ids(inst, search, move.plan) == {"uav0": [([], "g0"), (["a0", "a1", "a2"], "g0")]}
    assert move.timing == pytest.approx((640.0, 4400.0))
    agrees(inst, search, move)
