"""Exchange (search/moves/exchange.py), by hand on the tiny line: a task swaps with its nearest
task of another sortie."""
import pytest
from search_cases import agrees, ids, plan_search, recharge, line

from coroute_ros.heuristics.search.moves.exchange import Exchange

NEAR = (100.0 ** 2 + 2000.0 ** 2) ** 0.5  # g0 to any task
FAR = (200.0 ** 2 + 4000.0 ** 2) ** 0.5  # a to d, or c to b


def test_a_task_swaps_with_its_nearest_in_another_sortie():
    """a (-100 m, 2 km), b (100 m, 2 km), c (-100 m, -2 km), d (100 m, -2 km); uav0 flies [a, d] then
    [c, b], each 2 x 2002.5 + 4005.0 = 8010.0 m: 2 x 801.0 s + 2 x 100 s = 1802.0 s. a's nearest task is
    b, in the other sortie: swapped, [b, d] and [c, a] fly 2 x 2002.5 + 4000 m each: 1801.0 s."""
    inst = line(aerial=((-100.0, 2000.0), (100.0, 2000.0), (-100.0, -2000.0), (100.0, -2000.0)))
    r0 = recharge("g0", "ugv0")
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, {"visit": "a3"}, r0, {"visit": "a2"}, {"visit": "a1"}, r0]},
                         {"ugv0": [recharge("g0", "uav0", "uav")] * 2})
    assert search.cur == pytest.approx((2 * (2 * NEAR + FAR) / 10.0 + 200.0, 2 * (2 * NEAR + FAR)))
    focus = next(f for f in Exchange().focuses(search) if f[0] == inst.index("a0"))
    move = Exchange().evaluate(search, focus)
    assert ids(inst, search, move.plan) == {"uav0": [(["a1", "a3"], "g0"), (["a2", "a0"], "g0")]}
    assert move.timing == pytest.approx((2 * (2 * NEAR + 4000.0) / 10.0 + 200.0, 2 * (2 * NEAR + 4000.0)))
    agrees(inst, search, move)
