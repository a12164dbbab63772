"""RuinRecreate (search/moves/ruin_recreate.py): a task's neighbourhood freed and put back where the
timer likes it best, by hand on the tiny line, and feasible on random missions."""
import numpy as np
import pytest
from search_cases import ids, line, plan_search, recharge, simulated

from coroute_ros.heuristics.plan_forms import read_plan
from coroute_ros.heuristics.polish import sortie_search
from coroute_ros.heuristics.search.moves.ruin_recreate import RuinRecreate
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate

R0 = recharge("g0", "ugv0")


@pytest.mark.parametrize("seed", range(4))
def test_two_sorties_on_one_line_become_one(seed):
    """a0 (0, 2 km) and a1 (0, 2.5 km) flown apart: 400 s + 100 s + 500 s + 100 s = 1100 s. Both are
    ruined (two tasks). The first goes back into the first sortie (alone, 4 or 5 km: a tie with the
    second sortie, which lands later), the second joins it (0 or 1 km more, against 4 or 5 km alone):
    one sortie of 5 km in either order, and the empty one goes with its recharge: 600 s."""
    inst = line(((0.0, 2000.0), (0.0, 2500.0)))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, R0, {"visit": "a1"}, R0]},
                         {"ugv0": [recharge("g0", "uav0", "uav")] * 2}, seed=seed)
    assert search.cur[0] == pytest.approx(1100.0)
    assert RuinRecreate()(search, 1)
    assert search.cur == pytest.approx((600.0, 5000.0))
    ((tasks, land),) = ids(inst, search)["uav0"]
    assert sorted(tasks) == ["a0", "a1"] and land == "g0"
    assert search.plan.orders == {"ugv0": [("uav0", 0)]}
    assert simulated(inst, search).mission_time_s == pytest.approx(600.0)


def test_a_plan_with_one_task_flown_is_left_alone():
    inst = line(((0.0, 2000.0),))
    search = plan_search(inst, {"uav0": [{"visit": "a0"}, R0]}, {"ugv0": [recharge("g0", "uav0", "uav")]})
    assert not RuinRecreate()(search, 3)


@pytest.mark.parametrize("team", [(2, 1), (2, 2), (4, 2)])
def test_recreated_plans_are_feasible_and_visit_every_point(team):
    """On random missions: after each kick the simulator confirms the timing, each task is flown
    once, and the points the plan visits (flown over or landed at) are the same; a kick that finds no
    feasible place for a task leaves the plan as it was."""
    inst = generate(15, 5, *team, seed=11)
    form = read_plan(inst, plan_greedy_construct(inst))
    made = 0
    for seed in range(8):
        search = sortie_search(inst, form, np.random.default_rng(seed))

        def points(plan):
            return {k for ss in plan.sorties.values() for tasks, land, _ in ss for k in (*tasks, land)}
        before = points(search.plan)
        flown = sorted(k for ss in search.plan.sorties.values() for s in ss for k in s[0])
        for moves in (2, 4):
            plan, cur = search.plan, search.cur
            if not RuinRecreate()(search, moves):
                assert search.plan is plan and search.cur == cur
                continue
            made += 1
            r = simulated(inst, search)
            assert r.feasible and r.mission_time_s == pytest.approx(search.cur[0], abs=1e-6)
            assert sorted(k for ss in search.plan.sorties.values() for s in ss for k in s[0]) == flown
            assert points(search.plan) == before
    assert made >= 8  # most kicks find a place for every task


def test_a_uav_in_the_air_keeps_its_landing():
    """Mid-mission, uav1 hovers at a0 (0, 1 km) with 150 J (1.5 km), enough to land at the depot and
    to take no task; uav0 flies a1 (0, 1.5 km) and a2 (0, 2 km) in two sorties. Recreated, both
    tasks go to uav0, and one of its sorties is left empty and goes; uav1's landing, empty too, stays
    (else uav1 would never land)."""
    state = {"time_s": 0.0, "visited": ["g0", "a0"],
             "uavs": {"uav0": {"at": "g0", "ready_s": 0.0, "battery_j": 1000.0},
                      "uav1": {"at": "a0", "ready_s": 0.0, "battery_j": 150.0}},
             "ugvs": {"ugv0": {"at_node": 0, "ready_s": 0.0}}}
    inst = line(((0.0, 1000.0), (0.0, 1500.0), (0.0, 2000.0)), uavs=("uav0", "uav1"), state=state)
    for seed in range(4):
        search = plan_search(inst, {"uav1": [R0], "uav0": [{"visit": "a1"}, R0, {"visit": "a2"}, R0]},
                             {"ugv0": [recharge("g0", "uav1", "uav")] + [recharge("g0", "uav0", "uav")] * 2},
                             seed=seed)
        assert RuinRecreate()(search, 1)
        assert ids(inst, search)["uav1"] == [([], "g0")]
        assert len(ids(inst, search)["uav0"]) == 1
        r = simulated(inst, search)
        assert r.feasible, [str(v) for v in r.violations]
        assert r.mission_time_s == pytest.approx(search.cur[0], abs=1e-6)
