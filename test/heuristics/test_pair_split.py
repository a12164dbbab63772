"""The pair search (heuristics/pair_split.py): each UAV with one UGV, tasks moved between pairs."""
import time

import numpy as np
import pytest

from coroute_ros.heuristics.pair_split import (_detours, applies, pair_instance, pair_plan, pairs_of,
                                               uav_orders)
from coroute_ros.heuristics.plan_forms import read_plan, write_plan
from coroute_ros.heuristics.split import OneTeamSplitter
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import MissionState, Team
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate


def test_detours_hand_computed():
    # four points on a line at x = 0, 10, 30, 15 m: flying point 3 before, between and after [1, 2]
    x = np.array([0.0, 10.0, 30.0, 15.0])
    fly = np.abs(x[:, None] - x[None, :])
    assert _detours(fly, [1, 2], 3).tolist() == [5.0, 0.0, 15.0]
    assert _detours(fly, [], 3).tolist() == [0.0]


def test_applies_to_equal_teams_of_two_or_more_from_the_start_only():
    assert applies(generate(6, 4, 2, 2, seed=0))
    assert applies(generate(6, 4, 3, 3, seed=0))
    assert not applies(generate(6, 4, 1, 1, seed=0))  # split.py's own case
    assert not applies(generate(6, 4, 2, 1, seed=0))
    inst = generate(6, 4, 2, 2, seed=0)
    state = MissionState(60.0, frozenset(), {u: inst.uav_start(u) for u in inst.team.uavs},
                         {g: inst.ugv_start(g) for g in inst.team.ugvs})
    assert not applies(inst.with_state(state))
    assert not applies(inst.with_state(None, team=Team(("uav0", "uav1"), ("ugv0", "ugv1"), failed=("uav1",))))


def _one_pair_flies_everything(inst):
    """A feasible plan of `inst` (2-2) in which uav0 with ugv0 visit every task and the others stay."""
    (u, g), (u1, g1) = pairs_of(inst)
    sp = OneTeamSplitter(inst.with_state(None, team=Team((u,), (g,))))
    order = [k for k, t in enumerate(inst.tasks) if t.id != inst.depot]
    _, sorties = sp.split(order)
    one = write_plan(inst, sp.to_form(sorties), {})
    return Plan(inst.name, {u: one.uavs[u], u1: []}, {g: one.ugvs[g], g1: []})


@pytest.mark.parametrize("seed", [0, 1])
def test_tasks_move_to_the_idle_pair_and_every_uav_keeps_its_ugv(seed):
    inst = generate(15, 5, 2, 2, seed=seed)
    lopsided = _one_pair_flies_everything(inst)
    before = simulate(inst, lopsided)
    assert before.feasible
    out = pair_plan(inst, lopsided, time.perf_counter() + 2.0)
    res = simulate(inst, out)
    assert res.feasible, [str(v) for v in res.violations[:2]]
    assert out.mission_time_s == pytest.approx(res.mission_time_s)
    assert res.mission_time_s < 0.8 * before.mission_time_s  # the second pair took a share of the work
    form = read_plan(inst, out)
    for u, g in pairs_of(inst):
        assert form.sorties[u], u
        assert {ugv for _, _, ugv in form.sorties[u]} == {g}


def test_the_mission_ends_when_the_last_pair_ends():
    """The pairs share nothing: each pair, planned alone (the other pair's tasks done), ends when
    it ends in the whole plan."""
    inst = generate(15, 5, 2, 2, seed=3)
    out = pair_plan(inst, plan_greedy_construct(inst), time.perf_counter() + 1.0)
    orders = uav_orders(inst, out)
    ends = []
    for u, g in pairs_of(inst):
        sub = pair_instance(inst, u, g, {inst.tasks[k].id for k in orders[u]})
        r = simulate(sub, Plan(inst.name, {u: out.uavs[u]}, {g: out.ugvs[g]}))
        assert r.feasible, [str(v) for v in r.violations[:2]]
        ends.append(r.mission_time_s)
    assert simulate(inst, out).mission_time_s == pytest.approx(max(ends), abs=1e-6)


def test_not_for_teams_it_does_not_serve():
    inst = generate(6, 4, 2, 1, seed=0)
    assert pair_plan(inst, plan_greedy_construct(inst), time.perf_counter() + 1.0) is None


def test_drl_keeps_the_pair_plan_only_when_shorter_and_checks_the_option():
    from coroute_ros.learning.planner import plan_drl

    inst = generate(15, 5, 2, 2, seed=4)
    off = plan_drl(inst, seed=0, samples=64, polish=0, pairs=0)
    assert "pairs_from_s" not in off.planner
    on = plan_drl(inst, seed=0, samples=64, polish=0, pairs=1.0)
    assert simulate(inst, on).feasible and simulate(inst, off).feasible
    if "pairs_from_s" in on.planner:
        assert on.mission_time_s < on.planner["pairs_from_s"]
    assert on.mission_time_s <= off.mission_time_s + 1e-6  # the same sample (no polish: timed), then the pairs
    for bad in (-1, True, "1"):
        with pytest.raises(InputError, match="pairs"):
            plan_drl(inst, pairs=bad)
