"""The constructive floor: feasible on every size and team, and basic properties of any plan."""
import numpy as np
import pytest
from builders import frozen_mid_mission
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coroute_ros.planners.greedy_construct import construct, plan_greedy_construct
from coroute_ros.problem.generator import DISTRIBUTIONS, generate
from coroute_ros.simulation.simulator import simulate

SIZES = [(15, 5), (45, 15), (60, 20), (75, 25), (0, 3), (3, 28)]
TEAMS = [(1, 1), (2, 1), (2, 2), (4, 2), (5, 3), (6, 4)]


@pytest.mark.parametrize("aerial,ground", SIZES)
@pytest.mark.parametrize("uavs,ugvs", TEAMS)
def test_greedy_construct_is_feasible_on_every_size_and_team(aerial, ground, uavs, ugvs):
    for seed in range(2):
        inst = generate(aerial, ground, uavs, ugvs, seed=seed)
        plan = plan_greedy_construct(inst)
        result = simulate(inst, plan)
        assert result.feasible, result.violations[:3]
        assert plan.mission_time_s == pytest.approx(result.mission_time_s, abs=0.1)


def lower_bounds(inst, plan, result):
    """Longest single agent's pure flying or driving time."""
    p = inst.params
    best = 0.0
    for name, steps in plan.uavs.items():
        pos = inst.index(inst.uav_start(name).at)
        flown = 0.0
        for s in steps:
            j = inst.index(s.point)
            flown += inst.flight_distances[pos, j]
            pos = j
        best = max(best, flown / p.uav_speed)
    for name in plan.ugvs:
        driven = sum(inst.roads.distance(t.road_path[0], t.road_path[-1]) for t in result.timelines[name])
        best = max(best, driven / p.ugv_speed)
    return best


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(aerial=st.integers(0, 40), ground=st.integers(3, 28), uavs=st.integers(1, 6), ugvs=st.integers(1, 4),
       dist=st.sampled_from(DISTRIBUTIONS), seed=st.integers(0, 10**6), noise=st.sampled_from([0.0, 0.5, 2.0]))
def test_random_constructive_plans_are_feasible(aerial, ground, uavs, ugvs, dist, seed, noise):
    inst = generate(aerial, ground, uavs, ugvs, dist, seed=seed)
    plan = construct(inst, np.random.default_rng(seed), noise).to_plan({"method": "randomised"})
    result = simulate(inst, plan)
    assert result.feasible, result.violations[:3]
    assert abs(plan.mission_time_s - result.mission_time_s) <= 0.1
    assert result.mission_time_s >= lower_bounds(inst, plan, result) - 1e-6
    # every UAV that flew ends on a UGV, and every task is visited
    assert result.visited == {t.id for t in inst.tasks}


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), cut=st.floats(0.1, 0.9), uavs=st.integers(1, 4), ugvs=st.integers(1, 3))
def test_plans_from_a_mid_mission_state_are_feasible(seed, cut, uavs, ugvs):
    """Run greedy partway, freeze every agent where it is, and plan the rest from that state."""
    inst = generate(20, 6, uavs, ugvs, seed=seed)
    mid, t_cut = frozen_mid_mission(inst, cut)
    plan = plan_greedy_construct(mid)
    replanned = simulate(mid, plan)
    assert replanned.feasible, replanned.violations[:3]
    assert replanned.mission_time_s >= t_cut
