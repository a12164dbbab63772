"""ShiftStop (search/moves/shift_stop.py), by hand on the tiny line: a sortie ends at the next stop."""
import pytest
from builders import tiny_instance
from search_cases import agrees, ids, recharge, stop_search

from coroute_ros.heuristics.search.moves.shift_stop import ShiftStop

A0 = (2000.0 ** 2 + 1000.0 ** 2) ** 0.5  # g0 to a0 (2 km, 1 km)
A1 = (1000.0 ** 2 + 500.0 ** 2) ** 0.5  # g0 or g1 to a1 (1 km, 500 m)


def test_a_sortie_ends_at_the_next_stop():
    """The UGV recharges uav0 at the depot after a0 (out and back: 447.2 s to 547.2 s), then drives to
    g1 (947.2 s), where uav0 lands after a1 at 770.8 s and waits: 1047.2 s. With a0's sortie ending at
    g1 first (323.6 s; the UGV there at 400 s, the depot's stop left without a landing), a1 is flown
    from g1 and back: 723.6 s, 823.6 s."""
    inst = tiny_instance(aerial=((2000.0, 1000.0), (1000.0, 500.0)))
    search = stop_search(inst, {"uav0": [{"visit": "a0"}, recharge("g0", "ugv0"), {"visit": "a1"},
                                         recharge("g1", "ugv0")]},
                         {"ugv0": [recharge("g0", "uav0", "uav"), recharge("g1", "uav0", "uav")]})
    assert search.cur[0] == pytest.approx(2 * A0 / 10.0 + 400.0 + 100.0 + 100.0)
    op = ShiftStop()
    assert op.focuses(search) == [("uav0", 0, 1), ("uav0", 1, 0)]
    move = op.evaluate(search, ("uav0", 0, 1))
    assert ids(inst, search, move.plan) == {"uav0": [(["a0"], "g1"), (["a1"], "g1")]}
    assert [s[2] for s in move.plan.sorties["uav0"]] == [1, 1]
    assert move.timing == pytest.approx((500.0 + 2 * A1 / 10.0 + 100.0, A0 + 1000.0 + 2 * A1))
    agrees(inst, search, move)
