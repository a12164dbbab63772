"""The order-and-split search of one UAV with one UGV (heuristics/split.py): its dynamic program
against the simulator and a brute force, and the search against the exact optimum."""
import dataclasses
import itertools
import random
import time

import numpy as np
import pytest

from coroute_ros.exact.planner import plan_exact
from coroute_ros.heuristics.plan_forms import write_plan
from coroute_ros.heuristics.split import OneTeamSplitter, _neighbours, applies, resplit, uav_orders
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import RECHARGE, VISIT, Plan, Step
from coroute_ros.simulation.simulator import simulate


def linear(inst, minimum_s=120.0):
    params = dataclasses.replace(inst.params, recharge_model="linear", recharge_min_s=minimum_s)
    return dataclasses.replace(inst, params=params)


def instances():
    out = [generate(6, 4, 1, 1, seed=s) for s in range(4)]
    out += [generate(10, 5, 1, 1, seed=s, roads="grid:4x4") for s in range(2)]
    out += [linear(generate(8, 4, 1, 1, seed=7)), linear(generate(8, 4, 1, 1, seed=8), 0.0)]
    return out


@pytest.mark.parametrize("k", range(8))
def test_split_times_equal_the_simulator_on_random_orders(k):
    """Random orders: the split's mission end is the simulated time of the plan it builds, and the
    batched evaluation gives the same ends as one-by-one."""
    inst = instances()[k]
    sp = OneTeamSplitter(inst)
    rng = random.Random(k)
    open_tasks = [i for i, t in enumerate(inst.tasks) if t.id not in inst.start_visited()]
    orders = []
    for _ in range(12):
        o = list(open_tasks)
        rng.shuffle(o)
        orders.append(o)
    batched = sp.split_many(np.array(orders))
    for o, b in zip(orders, batched):
        cost, sorties = sp.split(o)
        assert cost == pytest.approx(b, abs=1e-9)
        res = simulate(inst, write_plan(inst, sp.to_form(sorties), {}))
        assert res.feasible, [str(v) for v in res.violations[:2]]
        assert abs(res.mission_time_s - cost) <= 0.1


@pytest.mark.parametrize("seed", [0, 5, 13])  # orders whose best split needs no relocation
def test_split_is_no_worse_than_any_cut_and_landing_choice(seed):
    """Brute force over every cut of a 6-task order and every landing point of every sortie
    (relocations left out, so the seeds are orders whose best split has none: then it is the
    brute force's best)."""
    inst = generate(4, 3, 1, 1, seed=seed)
    sp = OneTeamSplitter(inst)
    ids = [t.id for t in inst.tasks]
    order = uav_orders(inst, plan_greedy_construct(inst))["uav0"]  # an order some cut makes feasible
    assert len(order) == 6
    best = float("inf")
    ground = list(inst.ground_indices)
    for cuts in itertools.product([0, 1], repeat=len(order) - 1):
        pieces, cur = [], [order[0]]
        for task, cut in zip(order[1:], cuts):
            if cut:
                pieces.append(cur)
                cur = []
            cur.append(task)
        pieces.append(cur)
        for landings in itertools.product(ground, repeat=len(pieces)):
            uav = [st for piece, g in zip(pieces, landings)
                   for st in [Step(VISIT, ids[t]) for t in piece] + [Step(RECHARGE, ids[g], "ugv0")]]
            ugv = [Step(RECHARGE, ids[g], "uav0") for g in landings]
            res = simulate(inst, Plan(inst.name, {"uav0": uav}, {"ugv0": ugv}))
            if res.feasible:
                best = min(best, res.mission_time_s)
    assert np.isfinite(best)
    cost, sorties = sp.split(order)
    assert all(tasks for tasks, _ in sorties)
    assert cost == pytest.approx(best, abs=1e-6)


def airborne_instance(seed: int):
    """A 1-1 mission caught mid-sortie: the UAV in the air with part of its battery, the UGV still
    at the depot, a few tasks done."""
    from coroute_ros.planners.greedy_construct import fly_sortie
    from coroute_ros.planners.plan_builder import PlanBuilder
    from coroute_ros.problem.instance import MissionState, UavState, UgvState

    inst = generate(8, 4, 1, 1, seed=seed)
    b = PlanBuilder(inst)
    fly_sortie(b, "uav0", np.random.default_rng(seed), 0.3)
    ids = [t.id for t in inst.tasks]
    u, g = b.uavs["uav0"], b.ugvs["ugv0"]
    visited = {ids[i] for i in np.flatnonzero(b.visited)}
    state = MissionState(u.t, frozenset(visited), {"uav0": UavState(ids[u.pos], u.t, u.battery)},
                         {"ugv0": UgvState(g.node, g.t)})
    return inst.with_state(state)


@pytest.mark.parametrize("seed", [2, 4, 5])  # seeds whose first sortie ends in the air
def test_mid_mission_start_is_split_from_the_airborne_uav(seed):
    """The first sortie leaves from the start state (an airborne, partly drained UAV): every split
    of random orders is a feasible plan whose simulated time is the split's."""
    inst = airborne_instance(seed)
    start = inst.uav_start("uav0")
    assert not inst.tasks[inst.index(start.at)].is_ground and start.battery_j < inst.params.uav_battery_j
    sp = OneTeamSplitter(inst)
    rng = random.Random(seed)
    open_tasks = [i for i, t in enumerate(inst.tasks) if t.id not in inst.start_visited()]
    for _ in range(8):
        rng.shuffle(open_tasks)
        cost, sorties = sp.split(list(open_tasks))
        res = simulate(inst, write_plan(inst, sp.to_form(sorties), {}))
        assert res.feasible and abs(res.mission_time_s - cost) <= 0.1
    out = resplit(inst, plan_greedy_construct(inst), time.perf_counter() + 0.5)
    assert out is None or simulate(inst, out).mission_time_s < simulate(inst,
                                                                        plan_greedy_construct(inst)).mission_time_s


def test_resplit_reaches_the_proven_optimum_of_a_greedy_first_sortie():
    """U6G4 seed 10018, where the shipped policy's plan was 21 % above the optimum (a long first
    sortie, a costly last one): from greedy-construct's order the search finds the optimum."""
    inst = generate(6, 4, 1, 1, seed=10018)
    optimum = plan_exact(inst).mission_time_s
    greedy = plan_greedy_construct(inst)
    out = resplit(inst, greedy, time.perf_counter() + 30.0, patience=40)
    assert out is not None and simulate(inst, out).feasible
    assert out.mission_time_s == pytest.approx(optimum, abs=0.1)


def test_resplit_only_improves_and_only_one_uav_one_ugv_teams():
    inst = generate(6, 4, 2, 1, seed=1)
    assert not applies(inst)
    assert resplit(inst, plan_greedy_construct(inst), time.perf_counter() + 1.0) is None
    one = generate(6, 4, 1, 1, seed=2)
    opt = plan_exact(one)
    assert resplit(one, opt, time.perf_counter() + 0.5) is None  # nothing beats the optimum
    assert sorted(uav_orders(one, opt)["uav0"]) == sorted(i for i, t in enumerate(one.tasks)
                                                   if t.id not in one.start_visited())


def test_neighbours_are_permutations_one_move_away():
    order = [5, 3, 9, 1, 7]
    cands = _neighbours(order)
    assert len(cands) == 5 * 4 + 6  # 20 relocations (one task, every other place), 6 reversals of 3+ tasks
    for c in cands:
        assert sorted(c) == sorted(order)
        assert list(c) != order
