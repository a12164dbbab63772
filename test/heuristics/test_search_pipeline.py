"""The searches' pipeline under one time budget (heuristics/search_pipeline.py)."""
import time

import pytest

from coroute_ros.heuristics.search_pipeline import Clock, Stage, propose_construct_search, run_searches
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.simulator import simulate


def test_a_stage_takes_its_weights_share_of_the_time_left():
    clock = Clock(8.0)
    now = time.perf_counter()
    # weight 1 before stages of weight 3: a quarter of the ~8 s left
    assert clock.until(1.0, 3.0) - now == pytest.approx(2.0, abs=0.05)
    assert clock.until(2.0, 0.0) == pytest.approx(clock.end, abs=1e-9)  # the last stage: all of it
    spent = Clock(1.0, start=time.perf_counter() - 2.0)
    assert spent.left() == 0.0 and spent.until(1.0, 1.0) <= time.perf_counter()


def _recorder(name, log, sleep_s=0.0):
    def run(inst, plan, starts, deadline, seed, info):
        log.append((name, time.perf_counter(), deadline))
        time.sleep(sleep_s)
        return plan
    return run


def test_a_stage_that_ends_early_hands_its_time_on_and_overrides_replace_shares():
    inst = generate(6, 4, 2, 1, seed=1)
    plan = plan_greedy_construct(inst)
    log = []
    stages = (Stage("a", 1.0, lambda i: True, _recorder("a", log)),
              Stage("b", 1.0, lambda i: True, _recorder("b", log)),
              Stage("skipped", 5.0, lambda i: False, _recorder("skipped", log)))
    clock = Clock(1.0)
    info = {}
    assert run_searches(inst, plan, clock, info=info, stages=stages) is plan
    (a, a_at, a_end), (b, b_at, b_end) = log
    # a stage that does not apply takes no share: a gets half, b (done at once by a) all that is left
    assert a_end - a_at == pytest.approx(0.5 * (clock.end - a_at), abs=0.01)
    assert b_end == pytest.approx(clock.end, abs=1e-9)
    assert set(info["stages"]) == {"a", "b"}
    log.clear()
    run_searches(inst, plan, Clock(1.0), overrides={"a": 0, "b": 0.2}, stages=stages)
    (b, b_at, b_end), = log  # a off, b its 0.2 s
    assert b == "b" and b_end - b_at == pytest.approx(0.2, abs=0.01)
    log.clear()
    run_searches(inst, plan, Clock(0.1), stages=(Stage("slow", 1.0, lambda i: True, _recorder("slow", log, 0.15)),
                                                 Stage("late", 1.0, lambda i: True, _recorder("late", log))))
    assert [n for n, _, _ in log] == ["slow"]  # the budget is spent: the later stage does not start


@pytest.mark.parametrize("team", [(2, 1), (2, 2), (1, 1)])
def test_construct_search_is_feasible_never_worse_than_its_start_and_within_its_budget(team):
    inst = generate(8, 4, *team, seed=7)
    start = plan_greedy_construct(inst)
    t = time.perf_counter()
    plan = propose_construct_search(inst, time_limit=0.5, seed=0)
    took = time.perf_counter() - t
    r = simulate(inst, plan)
    assert r.feasible and r.mission_time_s <= start.mission_time_s + 1e-6
    assert took < 0.5 + 0.3 and plan.planner["budget_s"] == 0.5
    stages = set(plan.planner["seconds_by_stage"])
    assert "polish" in stages and ("pairs" in stages) == (team == (2, 2)) and ("resplit" in stages) == (team == (1, 1))


def test_the_exact_stage_proves_the_optimum_of_a_small_mission_and_ends_the_searches():
    """At most EXACT_MAX_AGENTS vehicles and 10 task points: the exact stage, bounded by the plan so far,
    returns the proven optimum and no stage runs after it; a 3-2 team (five vehicles) has no exact stage."""
    from coroute_ros.exact.planner import plan_exact

    inst = generate(6, 4, 2, 1, seed=2)
    plan = propose_construct_search(inst, time_limit=20.0, seed=0)
    assert plan.planner["optimal"] is True and "exact" in plan.planner["seconds_by_stage"]
    assert plan.mission_time_s == pytest.approx(plan_exact(inst).mission_time_s, abs=1e-6)
    assert simulate(inst, plan).feasible
    five = propose_construct_search(generate(6, 4, 3, 2, seed=2), time_limit=0.5, seed=0)
    assert "exact" not in five.planner["seconds_by_stage"] and "optimal" not in five.planner
