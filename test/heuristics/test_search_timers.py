"""The search evaluators are fast paths of the simulator: randomised comparisons hold them to it.

PlanTimer and GroupTimer (heuristics/search/) replay the kernel's rules (problem/rules.py) on
the searches' one plan form (plan_forms.SearchPlan; GroupTimer on one UGV's group read as a stop
plan). If either drifts from `simulate`, the local searches would
silently optimise the wrong thing; these tests fail instead. Plans come from the randomised greedy
construction and from random mutations of them (tasks moved between sorties, recharge orders
swapped, recharges handed to another UGV), under both recharge models, with and without
mid-mission states.
"""
import copy
import dataclasses

import numpy as np
import pytest
from builders import frozen_mid_mission, tiny_instance

from coroute_ros.heuristics.bilevel import plan_bilevel
from coroute_ros.heuristics.improve import GroupTimer, improve_groups, stop_plan, write_group
from coroute_ros.heuristics.plan_forms import (
    SearchPlan,
    groups_of,
    read_plan,
    start_builder,
    write_plan,
)
from coroute_ros.heuristics.search.plan_timer import PlanTimer
from coroute_ros.planners.greedy_construct import construct
from coroute_ros.planners.plan_builder import PlanBuilder
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.simulator import simulate

TIMING_RULES = {"battery", "deadlock"}  # what the mutations can break; visits the timers keep by construction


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
            form = read_plan(inst, plan)
            assert form is not None
            sorties, orders = form.sorties, form.orders
            for _ in range(int(rng.integers(0, 4))):
                sorties, orders = mutate(sorties, orders, rng)
            res = timer.evaluate(SearchPlan(sorties, orders))
            r = simulate(inst, write_plan(inst, SearchPlan(sorties, orders), {}))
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


def test_plan_timer_refuses_a_uav_in_the_air_that_never_lands():
    """As the simulator does (final_recharge): uav1 starts mid-mission in the air at a1 and has no
    sortie; with one that lands it at the depot (no task flown), the plan is timed."""
    state = {"time_s": 0.0, "visited": ["g0"],
             "uavs": {"uav0": {"at": "g0", "ready_s": 0.0, "battery_j": 1000.0},
                      "uav1": {"at": "a0", "ready_s": 0.0, "battery_j": 300.0}},
             "ugvs": {"ugv0": {"at_node": 0, "ready_s": 0.0}}}
    inst = tiny_instance(aerial=((0.0, 1000.0),), uavs=("uav0", "uav1"), state=state)
    timer, g0 = PlanTimer(inst), inst.index("g0")
    assert timer.must_land == ["uav1"]
    never = SearchPlan({"uav0": [], "uav1": []}, {"ugv0": []})
    assert timer.evaluate(never) is None
    assert "final_recharge" in {v.rule for v in simulate(inst, write_plan(inst, never, {})).violations}
    lands = SearchPlan({"uav0": [], "uav1": [[[], g0, "ugv0"]]}, {"ugv0": [("uav1", 0)]})
    assert timer.evaluate(lands) == pytest.approx((200.0, 1000.0))  # 1 km at 10 m/s, a 100 s recharge
    assert simulate(inst, write_plan(inst, lands, {})).mission_time_s == pytest.approx(200.0)


def _steps(plan):
    d = plan.to_dict()
    return d["uavs"], d["ugvs"]


def _mutate_group(part, rng):
    """Move a random task of one group's stop plan to another sortie of the group (may break a battery)."""
    cells = [(u, j) for u, ss in part.sorties.items() for j in range(len(ss))]
    full = [(u, j) for u, j in cells if part.sorties[u][j][0]]
    if full and rng.random() < 0.3:
        u, j = full[rng.integers(len(full))]
        task = part.sorties[u][j][0].pop()
        u2, j2 = cells[rng.integers(len(cells))]
        part.sorties[u2][j2][0].insert(0, task)


def _stop_major(form, groups, parts):
    """The groups' stop plans written back with each stop's recharges in UAV order (no timer)."""
    out = form.copy()
    for g, uavs in groups.items():
        stops = parts[g].stops[g]
        for u in uavs:
            out.sorties[u] = [[list(t), land, g] for t, land, _ in parts[g].sorties[u]]
        count, out.orders[g] = {u: 0 for u in uavs}, []
        for k in range(len(stops)):
            for u in uavs:
                for _ in (s for s in parts[g].sorties[u] if s[2] == k):
                    out.orders[g].append((u, count[u]))
                    count[u] += 1
    return out


def _time_mutated_groups(inst, form, groups, seen, rng):
    """Each UGV group's stop plan read from the form and mutated, and GroupTimer's result on it."""
    parts = {g: stop_plan(form, g, uavs, seen) for g, uavs in groups.items()}
    for part in parts.values():
        _mutate_group(part, rng)
    b0 = start_builder(inst, form)
    timers = {g: GroupTimer(inst, b0, g, uavs) for g, uavs in groups.items()}
    results = {g: timers[g].evaluate(parts[g]) for g in groups}
    return parts, timers, results


def _written_back(inst, form, groups, timers, parts, results):
    """The groups written back into a copy of the form; its plan must simulate feasibly to the timers' finish."""
    out = form.copy()
    for g, uavs in groups.items():
        write_group(out, g, uavs, timers[g], parts[g])
    r = simulate(inst, write_plan(inst, out, {}))
    assert r.feasible, (inst.name, [str(v) for v in r.violations[:2]])
    assert max(res[0] for res in results.values()) == pytest.approx(r.mission_time_s, abs=1e-6), inst.name
    return out


def test_group_timer_agrees_with_the_simulator():
    """GroupTimer times one UGV's group first come, first served at each stop; written back into the
    form in the order it serves them, the plan must simulate to the timer's finish (one group per UGV)."""
    rng = np.random.default_rng(1)
    checked = refused = 0
    for inst in [i for i in instances() if i.state is None]:
        for trial in range(16):
            plan = construct(inst, rng, 0.5).to_plan({})
            form = read_plan(inst, plan)
            groups = groups_of(form.sorties)
            if not groups:
                continue
            seen = {inst.index(inst.depot)}
            parts, timers, results = _time_mutated_groups(inst, form, groups, seen, rng)
            if any(res is None for res in results.values()):
                # the timer refuses only on a battery, which does not depend on the recharge order
                r = simulate(inst, write_plan(inst, _stop_major(form, groups, parts), {}))
                assert "battery" in {v.rule for v in r.violations}, inst.name
                refused += 1
                continue
            out = _written_back(inst, form, groups, timers, parts, results)
            assert sum(res[1] for res in results.values()) == pytest.approx(metres_flown(inst, out.sorties), abs=1e-6)
            checked += 1
    assert checked >= 30 and refused >= 3, (checked, refused)


def test_group_timer_after_fixed_landings_agrees_with_the_simulator():
    """From mid-mission states the bilevel heuristic first lands the airborne UAVs (the form's fixed
    recharges); GroupTimer starts after them, and the written-back plan simulates to its finish."""
    rng = np.random.default_rng(2)
    checked = with_fixed = 0
    for inst in [i for i in instances() if i.state is not None]:
        plan = plan_bilevel(inst, "gls", time_limit=0.2, improve=False)  # any bilevel plan: its shape, not its quality
        assert "fallback" not in plan.planner, plan.planner
        airborne = {u for u, track in PlanBuilder(inst).uavs.items() if track.needs_landing}
        fixed = {}
        form0 = read_plan(inst, plan)
        for g, order in form0.orders.items():  # the airborne UAVs' first recharges lead their UGV's list
            k = 0
            while k < len(order) and order[k][1] == 0 and order[k][0] in airborne:
                k += 1
            fixed[g] = k
        form = read_plan(inst, plan, fixed)
        groups = groups_of(form.sorties)
        assert groups and sum(form.fixed.values()) == len(airborne)
        with_fixed += bool(airborne)
        for trial in range(6):
            seen = {inst.index(t) for t in inst.start_visited()}
            seen |= {form.sorties[u][j][1] for g, n in form.fixed.items() for u, j in form.orders[g][:n]}
            parts, timers, results = _time_mutated_groups(inst, form, groups, seen, rng)
            if any(res is None for res in results.values()):
                continue
            _written_back(inst, form, groups, timers, parts, results)
            checked += 1
    assert checked >= 10 and with_fixed >= 2, (checked, with_fixed)


def test_plan_to_form_and_back_is_identity():
    """Plan -> SearchPlan -> Plan gives the same steps, and SearchPlan -> Plan -> SearchPlan the same
    form, for greedy, bilevel and randomly mutated plans (fresh and mid-mission instances)."""
    rng = np.random.default_rng(3)
    n = 0
    for inst in instances():
        plans = [construct(inst, rng, 0.5).to_plan({}) for _ in range(4)]
        plans.append(plan_bilevel(inst, "gls", time_limit=0.1))  # any bilevel plan: its shape, not its quality
        for plan in plans:
            form = read_plan(inst, plan)
            assert form is not None
            assert _steps(write_plan(inst, form, {})) == _steps(plan)
            for _ in range(3):
                sorties, orders = mutate(form.sorties, form.orders, rng)
                form2 = SearchPlan(sorties, orders)
                back = read_plan(inst, write_plan(inst, form2, {}))
                assert back.sorties == form2.sorties and back.orders == form2.orders
                n += 1
    assert n >= 100


def test_group_search_keeps_form_and_simulator_in_step():
    """improve_groups returns a form whose plan the simulator times to GroupTimer's finish."""
    rng = np.random.default_rng(4)
    for inst in [i for i in instances() if i.state is None][:6]:
        form = read_plan(inst, construct(inst, rng, 0.5).to_plan({}))
        groups = groups_of(form.sorties)
        if not groups:
            continue
        out = improve_groups(inst, form, groups, float("inf"), np.random.default_rng(0), rounds=1)
        seen = {inst.index(inst.depot)}
        b0 = start_builder(inst, out)
        finish = max(GroupTimer(inst, b0, g, uavs).evaluate(stop_plan(out, g, uavs, seen))[0]
                     for g, uavs in groups.items())
        r = simulate(inst, write_plan(inst, out, {}))
        assert r.feasible
        assert r.mission_time_s == pytest.approx(finish, abs=0.1)
        assert r.mission_time_s <= simulate(inst, write_plan(inst, form, {})).mission_time_s + 1e-6
