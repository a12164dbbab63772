"""The local search after any planner (heuristics/polish.py) as a whole: hand-computed cases on
the tiny line road, and never a worse or infeasible plan (each move alone: test_move_*.py)."""
import time

import numpy as np
import pytest
from builders import tiny_instance

from coroute_ros.heuristics.plan_forms import read_plan, write_plan
from coroute_ros.heuristics.polish import polish, sortie_search
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate


def _plan(inst, uavs, ugvs):
    plan = Plan.from_dict({"schema": "coroute.plan/1", "instance": inst.name, "planner": {}, "mission_time_s": None,
                           "uavs": uavs, "ugvs": ugvs})
    r = simulate(inst, plan)
    assert r.feasible, r.violations
    plan.mission_time_s = r.mission_time_s
    return plan


def test_merges_two_sorties_into_one():
    """a0 (0, 2 km) and a1 (0, -2 km) flown from the depot in separate sorties, then g1 (2 km down
    the road): 3 x (400 s flight + 100 s recharge) = 1500 s. One sortie over a0 and a1 (8 km, within
    the 10 km battery) saves a recharge: 900 s + the g1 trip 500 s = 1400 s at most."""
    inst = tiny_instance(aerial=((0.0, 2000.0), (0.0, -2000.0)))
    r0 = {"recharge": "g0", "ugv": "ugv0"}
    wasteful = _plan(inst, {"uav0": [{"visit": "a0"}, r0, {"visit": "a1"}, r0, {"visit": "g1"}, r0]},
                     {"ugv0": [{"recharge": "g0", "uav": "uav0"}] * 3})
    assert wasteful.mission_time_s == pytest.approx(1500.0)
    better = polish(inst, wasteful, time.perf_counter() + 0.5)
    assert better is not None
    r = simulate(inst, better)
    assert r.feasible and r.mission_time_s == pytest.approx(better.mission_time_s, abs=0.1)
    assert better.mission_time_s <= 1400.0 + 1e-6
    recharges = [s for s in better.uavs["uav0"] if s.action == "recharge"]
    assert len(recharges) <= 2


def test_nothing_to_gain_gives_none():
    """a0 at (1 km, 1 km): depot -> a0 -> g1 lands at 282.8 s, the UGV drives the 2 km in 400 s,
    the recharge ends at 500 s. Any other plan flies over g1 and back (582.8 s at best): none is faster."""
    inst = tiny_instance(aerial=((1000.0, 1000.0),))
    plan = _plan(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
                 {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
    assert plan.mission_time_s == pytest.approx(500.0)
    assert polish(inst, plan, time.perf_counter() + 0.2) is None


def test_never_worse_and_always_feasible_on_generated_instances():
    improved = 0
    for uavs, ugvs in ((1, 1), (2, 1), (4, 2), (2, 2)):
        for seed in range(3):
            inst = generate(15, 5, uavs, ugvs, seed=500 + seed)
            plan = plan_greedy_construct(inst)
            new = polish(inst, plan, time.perf_counter() + 0.2, seed=seed)
            if new is not None:
                r = simulate(inst, new)
                assert r.feasible, r.violations
                assert r.mission_time_s < plan.mission_time_s
                assert abs(r.mission_time_s - new.mission_time_s) <= 0.1
                improved += 1
    assert improved >= 4  # the constructive plans leave room (5 of these 12 measured)


def test_mid_mission_states_stay_feasible():
    """From a frozen mid-mission state (UAVs in the air with part of their battery) the search over
    sorties starts where each agent is; what it returns is feasible and faster."""
    from builders import frozen_mid_mission

    improved = 0
    for seed, cut in ((0, 0.3), (1, 0.5), (2, 0.7)):
        for uavs, ugvs in ((1, 1), (2, 2)):
            inst, _ = frozen_mid_mission(generate(15, 5, uavs, ugvs, seed=600 + seed), cut)
            plan = plan_greedy_construct(inst)
            new = polish(inst, plan, time.perf_counter() + 0.2)
            if new is not None:
                r = simulate(inst, new)
                assert r.feasible, r.violations
                assert r.mission_time_s < plan.mission_time_s
                improved += 1
    assert improved


def test_plan_read_back_pairs_recharges_per_ugv():
    """uav0 recharges on ugv0, then ugv1, then ugv0 again: each UGV's list pairs with that UAV's
    recharges on it, in order; written back, the plan is the same."""
    inst = tiny_instance(aerial=((0.0, 2000.0), (2000.0, 2000.0), (0.0, -2000.0)), ugvs=("ugv0", "ugv1"))
    plan = _plan(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"},
                                 {"visit": "a1"}, {"recharge": "g1", "ugv": "ugv1"},
                                 {"visit": "a2"}, {"recharge": "g0", "ugv": "ugv0"}]},
                 {"ugv0": [{"recharge": "g0", "uav": "uav0"}, {"recharge": "g0", "uav": "uav0"}],
                  "ugv1": [{"recharge": "g1", "uav": "uav0"}]})
    form = read_plan(inst, plan)
    assert form.orders == {"ugv0": [("uav0", 0), ("uav0", 2)], "ugv1": [("uav0", 1)]}
    back = write_plan(inst, form, {})
    assert back.to_dict()["uavs"] == plan.to_dict()["uavs"] and back.to_dict()["ugvs"] == plan.to_dict()["ugvs"]
    search = sortie_search(inst, form, np.random.default_rng(0))
    assert search.cur[0] == pytest.approx(plan.mission_time_s)


@pytest.mark.parametrize("team", [(2, 1), (2, 2)])
def test_patience_ends_a_converged_search_long_before_its_deadline(team):
    """With `patience`, the iterated search (group stage for one UGV, sortie stage always) stops
    after that many perturbations in a row without a better plan, not at the deadline; the result
    is still never worse than the start."""
    inst = generate(8, 4, *team, seed=21)
    start = plan_greedy_construct(inst)
    t0 = time.perf_counter()
    out = polish(inst, start, t0 + 60.0, seed=0, patience=3)
    assert time.perf_counter() - t0 < 20.0
    base = simulate(inst, start).mission_time_s
    assert out is None or simulate(inst, out).mission_time_s <= base + 1e-6
