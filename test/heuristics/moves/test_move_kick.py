"""Kick (search/moves/kick.py): random relocations that keep the plan feasible, in both plan forms."""
from search_cases import ids, plan_search, recharge, simulated, stop_search, line

from coroute_ros.heuristics.search.moves.kick import Kick

R0 = recharge("g0", "ugv0")
TWICE = {"ugv0": [recharge("g0", "uav0", "uav")] * 2}


def test_a_relocation_the_battery_cannot_take_is_not_made():
    """a0 (0, 4 km) and a1 (0, -4 km), 8 km each of a 10 km battery: neither fits the other's sortie,
    so whatever the kick makes leaves each task where it was."""
    inst = line(aerial=((0.0, 4000.0), (0.0, -4000.0)))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, R0, {"visit": "a1"}, R0]}, TWICE, seed=3)
    before = ids(inst, search)
    Kick()(search, 4)
    assert ids(inst, search) == before


def test_kicked_plans_stay_feasible_and_timed_in_both_forms():
    """Three tasks near the depot in two sorties: every kick leaves a feasible plan whose timing the
    simulator confirms, each task flown once."""
    inst = line(aerial=((0.0, 1000.0), (0.0, 1500.0), (500.0, 1000.0)))
    uavs = {"uav0": [{"visit": "a0"}, {"visit": "a1"}, R0, {"visit": "a2"}, R0]}
    for seed in range(6):
        for search, kick in ((plan_search(inst, uavs, TWICE, seed), Kick()),
                             (stop_search(inst, uavs, TWICE, seed), Kick(task_first=True))):
            assert kick(search, 3)
            r = simulated(inst, search)
            assert r.feasible and abs(r.mission_time_s - search.cur[0]) < 1e-6
            flown = sorted(t for ss in ids(inst, search).values() for tasks, _ in ss for t in tasks)
            assert flown == ["a0", "a1", "a2"]
