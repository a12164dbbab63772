"""TwoOpt (search/moves/two_opt.py), by hand on the tiny line: a sortie that crosses itself."""
import pytest
from builders import tiny_instance
from search_cases import agrees, plan_search, recharge

from coroute_ros.heuristics.search.engine import run
from coroute_ros.heuristics.search.moves.two_opt import TwoOpt


def test_two_opt_uncrosses_a_sortie():
    """depot -> a0 (0, 1 km) -> a1 (1 km, -1 km) -> a2 (1 km, 1 km) -> g1 (2 km, 0) -> depot crosses
    itself: 1000 + 2236.1 + 2000 + 1414.2 + 2000 = 8650.3 m, so the mission is 865.0 s of flight +
    100 s of recharge (the UGV waits at the depot). 2-opt leaves no improving reversal, and the
    mission shrinks by exactly the metres saved / 10 m/s."""
    inst = tiny_instance(aerial=((0.0, 1000.0), (1000.0, -1000.0), (1000.0, 1000.0)))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, {"visit": "a1"}, {"visit": "a2"}, {"visit": "g1"},
                                         recharge("g0", "ugv0")]}, {"ugv0": [recharge("g0", "uav0", "uav")]})
    assert search.cur[0] == pytest.approx(865.03 + 100.0, abs=0.01)
    move = TwoOpt().evaluate(search, None)
    agrees(inst, search, move)
    assert run(TwoOpt(), search)
    fly = inst.flight_distances
    tasks, land, _ = search.plan.sorties["uav0"][0]
    path = [inst.index("g0")] + tasks + [land]
    length = sum(fly[a, b] for a, b in zip(path, path[1:]))
    assert search.cur == pytest.approx((length / 10.0 + 100.0, length)) and length < 8650.3 - 100.0
    for a in range(len(path) - 3):
        for b in range(a + 2, len(path) - 1):
            crossed = fly[path[a], path[a + 1]] + fly[path[b], path[b + 1]]
            assert fly[path[a], path[b]] + fly[path[a + 1], path[b + 1]] >= crossed - 1e-6
    assert TwoOpt().evaluate(search, None) is None  # nothing left to uncross
