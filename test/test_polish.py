"""The local search after any planner (heuristics/polish.py) and its use after DRL sampling:
hand-computed cases on the tiny line road, and never a worse or infeasible plan."""
import time

import numpy as np
import pytest
from builders import tiny_instance

from coroute_ros.heuristics.plan_forms import read_plan, write_plan
from coroute_ros.heuristics.polish import polish, sortie_search
from coroute_ros.heuristics.search.engine import run
from coroute_ros.heuristics.search.moves.reassign import Reassign
from coroute_ros.heuristics.search.moves.swap_ugvs import SwapUgvs
from coroute_ros.heuristics.search.moves.two_opt import TwoOpt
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


def test_recharge_handed_to_the_other_ugv():
    """uav1 hops to a1 (0, 100 m) and back: recharged by ugv0 at the depot from 20 s to 120 s.
    ugv0 then drives the 2 km road to g1 (400 s), arriving at 520 s; uav0, over a0 (2 km, 2 km)
    to g1, lands at 482.8 s and waits: mission 620 s. ugv1 stands idle at the depot: handing it
    uav0's recharge (it reaches g1 at 400 s), or uav1's (then ugv0 drives at once), ends the
    mission at 582.8 s."""
    inst = tiny_instance(aerial=((2000.0, 2000.0), (0.0, 100.0)), uavs=("uav0", "uav1"), ugvs=("ugv0", "ugv1"))
    plan = _plan(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}],
                        "uav1": [{"visit": "a1"}, {"recharge": "g0", "ugv": "ugv0"}]},
                 {"ugv0": [{"recharge": "g0", "uav": "uav1"}, {"recharge": "g1", "uav": "uav0"}], "ugv1": []})
    assert plan.mission_time_s == pytest.approx(620.0)
    search = sortie_search(inst, read_plan(inst, plan), np.random.default_rng(0))
    assert search.cur[0] == pytest.approx(620.0)  # the fast timer agrees with the simulator
    assert run(Reassign(), search)
    assert search.cur[0] == pytest.approx(482.8427 + 100.0, abs=0.01)
    assert sorted(len(o) for o in search.plan.orders.values()) == [1, 1]  # either UGV may take either UAV
    # the whole search may take another way down: a1 moved into uav0's sortie, uav1 stays home
    # (depot -> a1 -> a0 -> g1, landing at 485.9 s on ugv0): 585.9 s; never worse than that
    better = polish(inst, plan, time.perf_counter() + 0.5)
    assert better is not None and simulate(inst, better).feasible
    assert better.mission_time_s <= 585.87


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


def test_two_opt_uncrosses_a_sortie():
    """depot -> a0 (0, 1 km) -> a1 (1 km, -1 km) -> a2 (1 km, 1 km) -> g1 (2 km, 0) -> depot
    crosses itself: 1000 + 2236.1 + 2000 + 1414.2 + 2000 = 8650.3 m, so the mission is 865.0 s of
    flight + 100 s of recharge (the UGV waits at the depot). 2-opt leaves no improving reversal,
    and the mission shrinks by exactly the metres saved / 10 m/s."""
    inst = tiny_instance(aerial=((0.0, 1000.0), (1000.0, -1000.0), (1000.0, 1000.0)))
    plan = _plan(inst, {"uav0": [{"visit": "a0"}, {"visit": "a1"}, {"visit": "a2"}, {"visit": "g1"},
                                 {"recharge": "g0", "ugv": "ugv0"}]},
                 {"ugv0": [{"recharge": "g0", "uav": "uav0"}]})
    assert plan.mission_time_s == pytest.approx(865.03 + 100.0, abs=0.01)
    search = sortie_search(inst, read_plan(inst, plan), np.random.default_rng(0))
    assert run(TwoOpt(), search)
    fly = inst.flight_distances
    tasks, land, _ = search.plan.sorties["uav0"][0]
    path = [inst.index("g0")] + tasks + [land]
    length = sum(fly[a, b] for a, b in zip(path, path[1:]))
    assert search.cur[0] == pytest.approx(length / 10.0 + 100.0)
    assert length < 8650.3 - 100.0
    for a in range(len(path) - 3):
        for b in range(a + 2, len(path) - 1):
            assert fly[path[a], path[b]] + fly[path[a + 1], path[b + 1]] >= fly[path[a], path[a + 1]] + fly[path[b], path[b + 1]] - 1e-6
    r = simulate(inst, write_plan(inst, search.plan, {}))
    assert r.feasible and r.mission_time_s == pytest.approx(search.cur[0], abs=0.1)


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


def test_two_recharges_trade_ugvs_back():
    """A plan whose UAVs each keep one UGV (the pair search's), and the same plan crossed: the last
    recharges of uav0 and uav1 trade UGVs, each taking the other's place. From the slower of the
    two, trading back to the other is among the move's candidates: it finds a trade, ends no later
    than the other, and the plan stays feasible."""
    from coroute_ros.heuristics.pair_split import pair_plan

    for seed in (2, 3):
        inst = generate(15, 5, 2, 2, seed=seed)
        # converged by patience, not cut by the clock: the same plan on any machine
        paired = read_plan(inst, pair_plan(inst, plan_greedy_construct(inst), time.perf_counter() + 60.0,
                                           patience=(5, 1)))
        crossed = paired.copy()
        (u, j), (u2, j2) = crossed.orders["ugv0"][-1], crossed.orders["ugv1"][-1]
        crossed.orders["ugv0"][-1], crossed.orders["ugv1"][-1] = (u2, j2), (u, j)
        crossed.sorties[u][j][2], crossed.sorties[u2][j2][2] = "ugv1", "ugv0"
        timer = sortie_search(inst, paired, np.random.default_rng(0)).timer
        slow, fast = sorted((paired, crossed), key=timer.evaluate, reverse=True)
        target = timer.evaluate(fast)
        assert timer.evaluate(slow)[0] > target[0] + 1.0  # the trade matters here
        search = sortie_search(inst, slow, np.random.default_rng(0))
        assert run(SwapUgvs(), search)
        assert search.cur <= target
        res = simulate(inst, write_plan(inst, search.plan, {}))
        assert res.feasible and res.mission_time_s == pytest.approx(search.cur[0], abs=0.1)
