"""Relocate (search/moves/relocate.py), by hand on the tiny line: the polish's sweep, the battery
filter that spares the timer, and the group search's move within a sortie."""
import pytest
from builders import tiny_instance
from search_cases import agrees, ids, plan_search, recharge, stop_search, line

from coroute_ros.heuristics.search.engine import run
from coroute_ros.heuristics.search.moves.relocate import Relocate

R0 = recharge("g0", "ugv0")
TWICE = {"ugv0": [recharge("g0", "uav0", "uav")] * 2}


def test_a_task_joins_the_other_sortie_and_the_emptied_one_goes():
    """a0 (0, 1 km) and a1 (0, 1.1 km) flown apart: 200 s + 100 s, then 220 s + 100 s: 620 s. Either
    moved into the other's sortie (2.2 km: 220 s + 100 s = 320 s) empties a sortie whose landing, the
    depot, is visited anyway: it goes with its recharge. The sweep then finds nothing more."""
    inst = line(aerial=((0.0, 1000.0), (0.0, 1100.0)))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, R0, {"visit": "a1"}, R0]}, TWICE)
    assert search.cur[0] == pytest.approx(620.0)
    op = Relocate()
    assert sorted(op.focuses(search)) == sorted(inst.index(t) for t in ("a0", "a1"))
    move = op.evaluate(search, inst.index("a1"))
    assert move.timing == pytest.approx((320.0, 2200.0))
    assert move.plan.orders == {"ugv0": [("uav0", 0)]} and len(move.plan.sorties["uav0"]) == 1
    agrees(inst, search, move)
    assert run(op, search) and search.cur == pytest.approx((320.0, 2200.0))


def test_a_place_the_battery_cannot_take_is_not_timed():
    """a0 (0, 4 km) and a1 (0, -4 km): 8 km each; one in the other's sortie would fly 16 km of a 10 km
    battery, so no candidate is timed."""
    inst = line(aerial=((0.0, 4000.0), (0.0, -4000.0)))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, R0, {"visit": "a1"}, R0]}, TWICE)
    timed, evaluate = [], search.timer.evaluate
    search.timer.evaluate = lambda plan: timed.append(plan) or evaluate(plan)
    assert Relocate().evaluate(search, inst.index("a1")) is None and not timed


def test_the_group_search_moves_a_task_within_its_sortie():
    """g0 -> a1 (2 km, 1 km) -> a0 (0, 1 km) -> g1 crosses back: 6472.1 m, landing at 647.2 s, recharged
    at once (the UGV is there at 400 s): 747.2 s. a1 after a0 (or a0 first): 4 km, 400 s + 100 s. Only
    the group search's relocate tries a task's own sortie."""
    inst = tiny_instance(aerial=((0.0, 1000.0), (2000.0, 1000.0)))
    uavs = {"uav0": [{"visit": "a1"}, {"visit": "a0"}, recharge("g1", "ugv0")]}
    ugvs = {"ugv0": [recharge("g1", "uav0", "uav")]}
    search = stop_search(inst, uavs, ugvs)
    op = Relocate(sweep=False, same_sortie=True)
    assert sorted(op.focuses(search)) == [("uav0", 0, 0), ("uav0", 0, 1)]
    for focus in op.focuses(search):
        move = op.evaluate(search, focus)
        assert ids(inst, search, move.plan) == {"uav0": [(["a0", "a1"], "g1")]}
        assert move.timing == pytest.approx((500.0, 4000.0))
        agrees(inst, search, move)
    assert Relocate().evaluate(plan_search(inst, uavs, ugvs), inst.index("a1")) is None


def test_a_uav_in_the_air_keeps_its_landing():
    """Mid-mission, uav1 hovers at a0 (0, 1 km) with 300 J and is to fly a1 (0, 1.5 km) and land at
    the depot; uav0 flies a2 (0, 2 km). a1 fits uav0's sortie at no cost (the same line), which
    empties uav1's: that sortie is uav1's landing, so it stays (1 km, 100 s), else uav1 would never
    land. The move still improves: 500 s either way, 5 km flown against 6."""
    state = {"time_s": 0.0, "visited": ["g0", "a0"],
             "uavs": {"uav0": {"at": "g0", "ready_s": 0.0, "battery_j": 1000.0},
                      "uav1": {"at": "a0", "ready_s": 0.0, "battery_j": 300.0}},
             "ugvs": {"ugv0": {"at_node": 0, "ready_s": 0.0}}}
    inst = line(((0.0, 1000.0), (0.0, 1500.0), (0.0, 2000.0)), uavs=("uav0", "uav1"), state=state)
    search = plan_search(inst, {"uav1": [{"visit": "a1"}, R0], "uav0": [{"visit": "a2"}, R0]},
                         {"ugv0": [recharge("g0", "uav1", "uav"), recharge("g0", "uav0", "uav")]})
    assert search.cur == pytest.approx((500.0, 6000.0))
    move = Relocate().evaluate(search, search.plan.sorties["uav1"][0][0][0])
    assert ids(inst, search, move.plan) == {"uav1": [([], "g0")], "uav0": [(["a1", "a2"], "g0")]}
    assert move.timing == pytest.approx((500.0, 5000.0))
    agrees(inst, search, move)
