"""Small searches for the operators' tests (test_move_*.py): a plan on the tiny line instance
(builders.tiny_instance: 10 m/s, 0.1 J/m, a 1000 J battery, 100 s recharges, g0 at the depot
and g1 2 km down the road, UGVs at 5 m/s; `line`: the same without g1) as the polish's search over
it, or as the group search's over its one UGV's stop plan, and what the simulator makes of a
search's plan."""
import numpy as np
import pytest
from builders import tiny_doc

from coroute_ros.heuristics.improve import GroupTimer, stop_plan, write_group
from coroute_ros.heuristics.plan_forms import read_plan, start_builder, write_plan
from coroute_ros.heuristics.polish import sortie_search
from coroute_ros.heuristics.search.engine import Search
from coroute_ros.problem.instance import Instance
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate


def line(aerial, **kw) -> Instance:
    """The tiny line without g1: the depot is its one ground point."""
    doc = tiny_doc(aerial=aerial, **kw)
    doc["tasks"] = [t for t in doc["tasks"] if t["id"] != "g1"]
    return Instance.from_dict(doc)


def feasible_plan(inst, uavs, ugvs) -> Plan:
    plan = Plan.from_dict({"schema": "coroute.plan/1", "instance": inst.name, "planner": {}, "mission_time_s": None,
                           "uavs": uavs, "ugvs": ugvs})
    r = simulate(inst, plan)
    assert r.feasible, [str(v) for v in r.violations]
    plan.mission_time_s = r.mission_time_s
    return plan


def plan_search(inst, uavs, ugvs, seed=0) -> Search:
    """The polish's search over the plan (PlanTimer)."""
    return sortie_search(inst, read_plan(inst, feasible_plan(inst, uavs, ugvs)), np.random.default_rng(seed))


def stop_search(inst, uavs, ugvs, seed=0) -> Search:
    """The group search over the plan's one UGV group (GroupTimer on its stop plan)."""
    form = read_plan(inst, feasible_plan(inst, uavs, ugvs))
    (g,) = form.orders
    team = list(form.sorties)
    timer = GroupTimer(inst, start_builder(inst, form), g, team)
    search = Search(stop_plan(form, g, team, {inst.index(inst.depot)}), timer, np.random.default_rng(seed))
    search.form = form  # to write the group back
    return search


def simulated(inst, search, plan=None):
    """The simulator's result on `plan` (default: the search's), written back if it is a stop plan."""
    plan = search.plan if plan is None else plan
    if plan.stops:
        form = search.form.copy()
        write_group(form, search.timer.ugv, search.timer.uavs, search.timer, plan)
        plan = form
    return simulate(inst, write_plan(inst, plan, {}))


def agrees(inst, search, move) -> None:
    """The move's timing is the simulator's on its plan."""
    r = simulated(inst, search, move.plan)
    assert r.feasible, [str(v) for v in r.violations]
    assert r.mission_time_s == pytest.approx(move.timing[0], abs=1e-6)


def ids(inst, search, plan=None) -> dict:
    """uav -> its sorties as ([task ids], landing id), for readable expectations."""
    plan = search.plan if plan is None else plan
    name = [t.id for t in inst.tasks]
    return {u: [([name[k] for k in s[0]], name[s[1]]) for s in ss] for u, ss in plan.sorties.items()}


def recharge(point, partner, key="ugv"):
    return {"recharge": point, key: partner}
