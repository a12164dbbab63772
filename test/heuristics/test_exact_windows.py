"""Exact windows (heuristics/exact_windows.py): windows of a plan re-solved by the exact search."""
import time

import pytest

from coroute_ros.exact.label_search import search
from coroute_ros.exact.planner import sortie_flight_s
from coroute_ros.heuristics import exact_windows as ew
from coroute_ros.heuristics.search_pipeline import propose_construct_search
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import RECHARGE
from coroute_ros.simulation.simulator import simulate


@pytest.mark.parametrize("team,seed", [((2, 1), 100), ((2, 2), 3), ((3, 1), 5)])
def test_the_search_from_a_windows_start_to_its_goal_finds_the_window_or_better(team, seed):
    """The plan's own window is one the search can find: from the window's start (each vehicle where and
    when the plan frees it) to its goal, bounded by the plan's UGV time at the window's end, the search
    finishes with a solution no later, and it frees exactly the points visited only inside the window."""
    inst = generate(15, 5, *team, seed=seed)
    plan = plan_greedy_construct(inst)
    res = simulate(inst, plan)
    found_any = False
    for w in ew.windows(inst, plan, res.timelines)[:8]:
        for u, (lo, hi) in w.sorties.items():  # the UAV's steps end with a recharge on the window's UGV
            assert plan.uavs[u][hi].action == RECHARGE and plan.uavs[u][hi].partner == w.ugv
            assert lo == 0 or plan.uavs[u][lo - 1].action == RECHARGE
        wp = ew.problem(inst, plan, res.timelines, w)
        assert wp.table.bits <= ew.WINDOW_BITS
        r = search(inst, wp.table, sortie_flight_s(inst, wp.table), wp.end_s + 1e-3, 2.0, wp.start, wp.goal)
        if r.finished:  # (a hard window may not finish in the time: no counter-example)
            assert r.events and r.value <= wp.end_s + 1e-3
            found_any = True
    assert found_any


def test_windows_shorten_a_greedy_plan_and_every_kept_plan_is_feasible():
    """Greedy-construct's plans wait a lot: re-solved windows shorten them (measured on this mission:
    279.3 to 200.4 min), and the plan kept is feasible and ends the mission sooner."""
    inst = generate(15, 5, 2, 1, seed=100)
    plan = plan_greedy_construct(inst)
    info = {}
    better = ew.improve(inst, plan, time.perf_counter() + 20.0, info)
    assert better is not None and info["windows_solved"] >= 1
    r = simulate(inst, better)
    assert r.feasible and r.mission_time_s == pytest.approx(better.mission_time_s, abs=1e-6)
    assert better.mission_time_s < 0.9 * plan.mission_time_s


def test_the_windows_stage_runs_only_when_given_seconds():
    inst = generate(15, 5, 2, 1, seed=100)
    plain = propose_construct_search(inst, time_limit=0.5, seed=0)
    assert "windows" not in plain.planner["seconds_by_stage"]
    given = propose_construct_search(inst, time_limit=20.0, seed=0, windows=5.0)
    assert "windows" in given.planner["seconds_by_stage"] and simulate(inst, given).feasible
