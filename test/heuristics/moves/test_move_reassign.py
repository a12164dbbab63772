"""Reassign (search/moves/reassign.py), by hand on the tiny line: a recharge handed to an idle UGV."""
import time

import pytest
from builders import tiny_instance
from search_cases import agrees, feasible_plan, plan_search, recharge

from coroute_ros.heuristics.polish import polish
from coroute_ros.heuristics.search.engine import run
from coroute_ros.heuristics.search.moves.reassign import Reassign
from coroute_ros.simulation.simulator import simulate

UAVS = {"uav0": [{"visit": "a0"}, recharge("g1", "ugv0")], "uav1": [{"visit": "a1"}, recharge("g0", "ugv0")]}
UGVS = {"ugv0": [recharge("g0", "uav1", "uav"), recharge("g1", "uav0", "uav")], "ugv1": []}


def test_recharge_handed_to_the_other_ugv():
    """uav1 hops to a1 (0, 100 m) and back: recharged by ugv0 at the depot from 20 s to 120 s. ugv0 then
    drives the 2 km road to g1 (400 s), arriving at 520 s; uav0, over a0 (2 km, 2 km) to g1, lands at
    482.8 s and waits: mission 620 s. ugv1 stands idle at the depot: handing it uav1's recharge (then
    ugv0 drives at once) ends the mission at 582.8 s."""
    inst = tiny_instance(aerial=((2000.0, 2000.0), (0.0, 100.0)), uavs=("uav0", "uav1"), ugvs=("ugv0", "ugv1"))
    search = plan_search(inst, UAVS, UGVS)
    assert search.cur[0] == pytest.approx(620.0)  # the fast timer agrees with the simulator
    op = Reassign()
    assert op.focuses(search)[:2] == [("ugv0", 0, "ugv1"), ("ugv0", 1, "ugv1")]
    move = op.evaluate(search, ("ugv0", 0, "ugv1"))
    assert move.plan.orders == {"ugv0": [("uav0", 0)], "ugv1": [("uav1", 0)]}
    assert move.timing[0] == pytest.approx(482.8427 + 100.0, abs=0.01)
    agrees(inst, search, move)
    assert run(op, search) and sorted(len(o) for o in search.plan.orders.values()) == [1, 1]
    # the whole search may take another way down: a1 moved into uav0's sortie, uav1 stays home
    # (depot -> a1 -> a0 -> g1, landing at 485.9 s on ugv0): 585.9 s; never worse than that
    better = polish(inst, feasible_plan(inst, UAVS, UGVS), time.perf_counter() + 0.5)
    assert better is not None and simulate(inst, better).feasible
    assert better.mission_time_s <= 585.87


def test_one_ugv_has_nothing_to_hand_over():
    inst = tiny_instance(aerial=((2000.0, 2000.0), (0.0, 100.0)), uavs=("uav0", "uav1"))
    search = plan_search(inst, UAVS, {"ugv0": UGVS["ugv0"]})
    assert Reassign().focuses(search) == []
