"""The search evaluators are fast paths of the simulator: randomised comparisons hold them to it.

PlanTimer (polish.py) and GroupTimer (improve.py) replay the kernel's rules (simulation/rules.py)
on the searches' own plan forms. If either drifts from `simulate`, the local searches would
silently optimise the wrong thing; these tests fail instead. Plans come from the randomised greedy
construction and from random mutations of them (tasks moved between sorties, recharge orders
swapped, recharges handed to another UGV), under both recharge models, with and without
mid-mission states.
"""
import copy
import dataclasses

import numpy as np
import pytest

from builders import frozen_mid_mission
from coroute_ros.heuristics.improve import GroupTimer
from coroute_ros.heuristics.plan_forms import build, group_form, groups_of, read_plan, write_plan
from coroute_ros.heuristics.polish import PlanTimer
from coroute_ros.planners.greedy_construct import construct
from coroute_ros.planners.plan_builder import PlanBuilder
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.simulator import simulate

TIMING_RULES = {"battery", "deadlock"}  # what the timers judge; visits and final landings they keep by construction


def linear(inst, minimum=120.0):
    params = dataclasses.replace(inst.params, recharge_model="linear", recharge_min_s=minimum)
    return dataclasses.replace(inst, params=params)


def instances():
    out = []
    for k, (a, g, u, v) in enumerate([(15, 5, 1, 1), (15, 5, 2, 2), (45, 15, 2, 1), (45, 15, 4, 2), (30, 10, 3, 3)]):
        inst = generate(a, g, u, v, seed=700 + k)
        out += [inst, linear(inst, 60.0 * k)]
        if k % 2:
            out.append(frozen_mid_mission(inst, 0.3)[0])
            out.append(frozen_mid_mission(linear(inst), 0.2)[0])
    return out


def mutate(sorties, orders, rng):
    """A random change of the searches' form: move a task, swap two recharges of a UGV, or hand
    a recharge to another UGV (at a random place). May break the battery or deadlock."""
    before = sorties, orders
    sorties, orders = copy.deepcopy(sorties), copy.deepcopy(orders)
    kind = rng.integers(3)
    every = [(u, j) for u, ss in sorties.items() for j in range(len(ss))]
    if kind == 0:
        full = [(u, j) for u, j in every if sorties[u][j][0]]
        if full:
            u, j = full[rng.integers(len(full))]
            task = sorties[u][j][0].pop(rng.integers(len(sorties[u][j][0])))
            u2, j2 = every[rng.integers(len(every))]
            sorties[u2][j2][0].insert(rng.integers(len(sorties[u2][j2][0]) + 1), task)
    elif kind == 1:
        g = list(orders)[rng.integers(len(orders))]
        if len(orders[g]) > 1:
            i = rng.integers(len(orders[g]) - 1)
            if orders[g][i][0] != orders[g][i + 1][0]:  # one UAV's own recharges keep their order in a Plan
                orders[g][i], orders[g][i + 1] = orders[g][i + 1], orders[g][i]
    elif len(orders) > 1:
        g, g2 = (str(x) for x in rng.choice(list(orders), 2, replace=False))
        if orders[g]:
            u, j = orders[g].pop(rng.integers(len(orders[g])))
            orders[g2].insert(rng.integers(len(orders[g2]) + 1), (u, j))
            sorties[u][j][2] = g2
    # a Plan lists one UAV's recharges on a UGV in flight order: keep only forms it can express
    for order in orders.values():
        for u in sorties:
            mine = [j for w, j in order if w == u]
            if mine != sorted(mine):
                return before
    return sorties, orders


def metres_flown(inst, sorties) -> float:
    total = 0.0
    for u, ss in sorties.items():
        pos = inst.index(inst.uav_start(u).at)
        for tasks, land, _ in ss:
            for j in tasks + [land]:
                total += inst.flight_distances[pos, j]
                pos = j
    return total


def test_plan_timer_agrees_with_the_simulator():
    rng = np.random.default_rng(0)
    checked = infeasible = 0
    for inst in instances():
        timer = PlanTimer(inst)
        for trial in range(10):
            plan = construct(inst, rng, 0.5).to_plan({})
            read = read_plan(inst, plan)
            assert read is not None
            sorties, orders = read
            for _ in range(int(rng.integers(0, 4))):
                sorties, orders = mutate(sorties, orders, rng)
            res = timer.evaluate(sorties, orders)
            r = simulate(inst, write_plan(inst, sorties, orders, {}))
            broken = {v.rule for v in r.violations} & TIMING_RULES
            if res is None:
                infeasible += 1
                assert broken, f"{inst.name}: the timer refuses a plan the simulator times"
                continue
            assert not broken, f"{inst.name}: the timer accepts a plan the simulator refuses: {broken}"
            assert res[0] == pytest.approx(r.mission_time_s, abs=1e-6), inst.name
            assert res[1] == pytest.approx(metres_flown(inst, sorties), abs=1e-6)
            checked += 1
    assert checked >= 80 and infeasible >= 10, (checked, infeasible)


def test_group_timer_agrees_with_the_built_plan():
    """GroupTimer times one UGV's group first come, first served at each stop, as bilevel.build
    assembles it; the plan build makes must simulate to the timer's finish (one group per UGV)."""
    rng = np.random.default_rng(1)
    checked = refused = 0
    for inst in [i for i in instances() if i.state is None]:
        for trial in range(16):
            plan = construct(inst, rng, 0.5).to_plan({})
            sorties, orders = read_plan(inst, plan)
            groups = groups_of(sorties)
            if not groups:
                continue
            parts = {g: group_form(inst, sorties, orders[g], uavs) for g, uavs in groups.items()}
            for g, part in parts.items():  # move a random task to another sortie of the group
                cells = [(k, ui, si) for k, rk in enumerate(part["routes"]) for ui, r in enumerate(rk)
                         for si in range(len(r))]
                full = [c for c in cells if part["routes"][c[0]][c[1]][c[2]]]
                if full and rng.random() < 0.3:
                    k, ui, si = full[rng.integers(len(full))]
                    task = part["routes"][k][ui][si].pop()
                    k2, ui2, si2 = cells[rng.integers(len(cells))]
                    part["routes"][k2][ui2][si2].insert(0, task)
            b0 = PlanBuilder(inst)
            results = {g: GroupTimer(inst, b0, g, uavs).evaluate(parts[g]["seqs"], parts[g]["routes"],
                                                               parts[g]["required"]) for g, uavs in groups.items()}
            sol = {key: {g: parts[g][key] for g in groups} for key in ("seqs", "routes", "required")}
            sol["prelude"] = []
            built = build(inst, groups, sol).to_plan({})
            r = simulate(inst, built)
            if any(res is None for res in results.values()):
                assert not r.feasible, inst.name
                refused += 1
                continue
            assert r.feasible, (inst.name, [str(v) for v in r.violations[:2]])
            assert max(res[0] for res in results.values()) == pytest.approx(r.mission_time_s, abs=1e-6), inst.name
            checked += 1
    assert checked >= 30 and refused >= 3, (checked, refused)
