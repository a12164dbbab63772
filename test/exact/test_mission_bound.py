"""The relaxation bound of exact/mission_bound.py: hand-computed parts, and no plan below it."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coroute_ros.exact.mission_bound import IDEA, apart_tasks, mission_lower_bound, path_cover_m
from coroute_ros.exact.planner import plan_exact, plan_lower_bound
from coroute_ros.methods import registry
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.problem.params import VehicleParams
from coroute_ros.simulation.simulator import simulate
from builders import tiny_instance

APART = ((0.0, 4000.0), (2000.0, -4000.0))  # 4 km from g0 and g1: 16.2 km through both, over the 10 km range


def test_two_tasks_too_far_apart_for_one_sortie_are_bounded_by_hand():
    # a0 lands no sooner than (4000 + 4000) / 10 = 800 s (back at g0); a1 no sooner than
    # (sqrt(2000^2 + 4000^2) + 4000) / 10 = 847.2 s (at g1, which the UGV reaches at 400 s)
    landing_a1 = (math.hypot(2000.0, 4000.0) + 4000.0) / 10.0
    one = mission_lower_bound(tiny_instance(aerial=APART))
    assert one.apart == ("a0", "a1") and one.sorties == 2
    assert one.flight_m == pytest.approx(16000.0)  # each flown out and back from its nearest ground point
    assert one.parts["uav_work"] == pytest.approx(1600.0 + 2 * 100.0)  # 16 km at 10 m/s, two recharges
    assert one.parts["ugv_work"] == pytest.approx(800.0 + 2 * 100.0)  # both recharges after a0's landing
    assert one.parts["farthest"] == pytest.approx(landing_a1 + 100.0)
    assert one.value_s == pytest.approx(1800.0)
    two = mission_lower_bound(tiny_instance(aerial=APART, uavs=("uav0", "uav1")))
    assert two.parts["uav_work"] == pytest.approx(900.0)  # the same work over two UAVs
    assert two.value_s == pytest.approx(1000.0)  # the one UGV's recharges
    # the optima (one UAV: 800 + 100 + 847.2 + 100; two: the UGV's second recharge at g1 ends 1047.2 s)
    assert plan_exact(tiny_instance(aerial=APART)).mission_time_s == pytest.approx(1800.0 + landing_a1 - 800.0)


def test_the_path_cover_takes_trips_home_or_cycles_whichever_is_shorter():
    # tasks 0 and 1 are 1 km apart, task 2 is 9 km from both, every task 3 km from the ground: 0 and 1
    # close a cycle (2 x 1 km: the relaxation allows it), 2 flies out and back (2 x 3 km)
    between = np.array([[0, 1000, 9000], [1000, 0, 9000], [9000, 9000, 0]], dtype=float)
    home = np.array([3000.0, 3000.0, 3000.0])
    assert path_cover_m(between, home) == pytest.approx(2000.0 + 6000.0)
    assert path_cover_m(between[1:, 1:], home[1:]) == pytest.approx(12000.0)  # two trips beat an 18 km cycle
    assert path_cover_m(np.zeros((0, 0)), np.zeros(0)) == 0.0


def test_apart_tasks_share_no_sortie_and_a_near_pair_is_not_apart():
    between = np.array([[0, 1000, 9000], [1000, 0, 9000], [9000, 9000, 0]], dtype=float)
    home = np.array([4000.0, 4000.0, 3000.0])
    chosen = apart_tasks(home, between, range_m=10000.0)
    assert len(chosen) == 2 and 2 in chosen  # 0 and 1 fit one sortie (9 km); either of them with 2 does not


@pytest.mark.parametrize("team", [(1, 1), (2, 1), (2, 2), (3, 1), (1, 2)])
def test_no_optimum_lies_below_the_bound(team):
    for seed in range(4):
        inst = generate(5, 3, *team, seed=seed)
        optimum = plan_exact(inst).mission_time_s
        assert 0.0 < mission_lower_bound(inst).value_s <= optimum + 1e-6, seed


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(aerial=st.integers(0, 45), ground=st.integers(3, 15), uavs=st.integers(1, 6), ugvs=st.integers(1, 4),
       seed=st.integers(0, 10**6), linear=st.booleans(), reserve=st.sampled_from([0.0, 0.1]))
def test_no_plan_lies_below_the_bound(aerial, ground, uavs, ugvs, seed, linear, reserve):
    params = VehicleParams(battery_reserve=reserve, **({"recharge_model": "linear", "recharge_min_s": 120.0}
                                                       if linear else {}))
    inst = generate(aerial, ground, uavs, ugvs, seed=seed, params=params)
    result = simulate(inst, plan_greedy_construct(inst))
    assert result.feasible
    assert mission_lower_bound(inst).value_s <= result.mission_time_s + 1e-6


@pytest.mark.parametrize("size,team", [((15, 5), (2, 1)), ((45, 15), (4, 2))])
def test_lower_bound_certifies_paper_sized_missions_of_any_team(size, team):
    inst = generate(*size, *team, seed=3)
    plan = plan_lower_bound(inst)
    assert simulate(inst, plan).feasible
    bound = plan.planner["lower_bound_s"]
    assert plan.planner["bound"] == IDEA and plan.planner["optimal"] is False
    assert bound < plan.mission_time_s  # greedy-construct's plan beside it
    drl = simulate(inst, registry.plan(inst, "drl", samples=64)).mission_time_s
    assert 0.4 * drl < bound <= drl  # (at these sizes it certifies a gap under 60 %, not the true gap)


def test_the_label_search_completion_tables_count_sorties_and_flight_by_hand():
    """What the tasks left need, from the exact search's completion bound (exact/label_search.py)."""
    from coroute_ros.exact.label_search import completion_tables
    from coroute_ros.exact.planner import sortie_flight_s
    from coroute_ros.exact.sorties import build_sortie_table

    inst = tiny_instance(aerial=APART)
    table = build_sortie_table(inst, inst.start_visited())
    sorties, flight = completion_tables(sortie_flight_s(inst, table), table.ground_bit)
    bit = {inst.tasks[int(t)].id: 1 << b for b, t in enumerate(table.open_tasks)}
    a0, a1, g1 = bit["a0"], bit["a1"], bit["g1"]
    assert (sorties[a0], flight[a0]) == (1, pytest.approx(800.0))  # g0 -> a0 -> g0, 8 km
    assert (sorties[a0 | a1], flight[a0 | a1]) == (2, pytest.approx(1600.0))  # no sortie holds both
    assert sorties[g1] == 1 and flight[g1] == 0.0  # from its best take-off point: g1 itself, flying nowhere
    # a0 and g1: one sortie (g0 -> a0 -> g1, 847.2 s) or the least flight (a0 and back, 800 s, then g1
    # for nothing): each table takes its own least
    assert (sorties[a0 | g1], flight[a0 | g1]) == (1, pytest.approx(800.0))


def test_the_drive_through_every_group_is_the_shortest_by_hand():
    from coroute_ros.exact.mission_bound import drives_s, shared_drive_s, walk_s

    line = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]])  # three points 1 s apart on a road
    assert walk_s(line, 0, [np.array([2]), np.array([1])]) == pytest.approx(2.0)  # through 1 on the way to 2
    assert walk_s(line, 1, [np.array([0]), np.array([2])]) == pytest.approx(3.0)  # one end, then the other
    assert walk_s(line, 0, [np.array([0, 2])]) == 0.0  # the start is one of the group's points
    assert walk_s(line, 0, []) == 0.0
    # from the middle to both ends: one UGV drives 1 + 2 s, two share it out, 1 s each
    drives = drives_s(line, 1, [np.array([0]), np.array([2])])
    assert list(drives) == [0.0, 1.0, 1.0, 3.0]
    assert shared_drive_s(drives, 1) == 3.0 and shared_drive_s(drives, 2) == 2.0 and shared_drive_s(drives, 3) == 2.0


def test_one_ugv_drives_to_where_apart_tasks_land():
    # an 8.2 km range: a0's sortie can land only at g0 (the depot), a1's only at g1 (8.47 km the other
    # way), so the UGV drives the 2 km to g1 at 1 m/s (2000 s) besides its two recharges (200 s)
    inst = tiny_instance(aerial=APART, uavs=("uav0", "uav1"), params={"uav_battery_j": 820.0, "ugv_speed": 1.0})
    bound = mission_lower_bound(inst)
    assert bound.apart == ("a0", "a1")
    assert bound.parts["ugv_work"] == pytest.approx(2000.0 + 2 * 100.0)
    assert bound.value_s <= plan_exact(inst).mission_time_s + 1e-6
