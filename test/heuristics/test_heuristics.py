"""The bilevel heuristic: set cover, UGV TSP, E-VRPTW, and every plan judged by the simulator."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from builders import frozen_mid_mission

from coroute_ros.heuristics.bilevel import cover_radius_m, plan_bilevel
from coroute_ros.heuristics.evrptw import VehicleStart, solve_evrptw
from coroute_ros.heuristics.set_cover import CoverError, assign_to_stops, min_set_cover
from coroute_ros.heuristics.tsp import order_stops, route_ugvs
from coroute_ros.methods import registry
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.simulator import simulate


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), aerial=st.integers(0, 40), ground=st.integers(3, 20))
def test_set_cover_covers_every_task(seed, aerial, ground):
    inst = generate(aerial, ground, seed=seed)
    radius = cover_radius_m(inst)
    dist = inst.flight_distances
    tasks = np.arange(len(inst.tasks))
    depot = inst.index(inst.depot)
    stops = min_set_cover(dist, tasks, inst.ground_indices, radius, forced=[depot])
    assert depot in stops
    assert set(stops) <= set(inst.ground_indices.tolist())
    assert (dist[np.ix_(tasks, stops)].min(axis=1) <= radius).all()
    parts = assign_to_stops(dist, tasks, stops, radius)
    assert sorted(t for v in parts.values() for t in v) == tasks.tolist()
    for s, members in parts.items():
        for t in members:  # nearest stop within coverage
            assert dist[t, s] <= radius
            assert dist[t, s] <= dist[t, stops].min() + 1e-9


def test_set_cover_is_minimum_on_a_hand_case():
    # points on a line; candidates at 0, 10, 20, 30; radius 10 -> {10, 30} or {0, 20}-like covers of size 2
    xs = np.array([0.0, 10.0, 20.0, 30.0, 5.0, 25.0])
    dist = np.abs(xs[:, None] - xs[None, :])
    stops = min_set_cover(dist, range(6), [0, 1, 2, 3], radius=10.0)
    assert len(stops) == 2
    with pytest.raises(CoverError):
        min_set_cover(dist, range(6), [0], radius=10.0)


def test_tsp_order_starts_at_the_depot_and_visits_every_stop():
    inst = generate(15, 8, seed=3)
    road = inst.roads.distances
    depot_node = inst.task(inst.depot).road_node
    stops = [int(inst.tasks[g].road_node) for g in inst.ground_indices]
    order = order_stops(road, depot_node, stops, ugv_speed=4.5, time_limit=0.5)
    assert sorted(order) == sorted(stops)
    assert order[0] == depot_node  # the depot is a stop at distance 0: first
    # an open path along three straight roads never drives more than twice the network length
    length = sum(road[a, b] for a, b in zip([depot_node] + order, order))
    assert length <= 2 * sum(road[a, b] for a, b in inst.roads.edges) + 1e-6


def test_several_ugvs_split_the_stops():
    inst = generate(30, 12, seed=4)
    road = inst.roads.distances
    depot_node = inst.task(inst.depot).road_node
    stops = [int(inst.tasks[g].road_node) for g in inst.ground_indices]
    routes = route_ugvs(road, [depot_node, depot_node], stops, work=[600.0] * len(stops),
                        uavs_per_ugv=[1, 1], ugv_speed=4.5, time_limit=0.5)
    assert sorted(k for r in routes for k in r) == list(range(len(stops)))


def test_evrptw_sorties_fit_the_battery_and_end_at_the_stop():
    inst = generate(12, 4, 2, 1, seed=5)
    p = inst.params
    dist = inst.flight_distances
    depot = inst.index(inst.depot)
    radius = cover_radius_m(inst)
    parts = assign_to_stops(dist, range(len(inst.tasks)), [int(g) for g in inst.ground_indices], radius)
    tasks = [t for t in parts[depot] if t != depot]
    vehicles = [VehicleStart(depot, 0.0, 0.0, False) for _ in range(2)]
    routes = solve_evrptw(dist, tasks, depot, 0.0, vehicles, p.range_m, p.uav_speed, p.recharge_s, "gls", 0.3)
    assert routes is not None
    seen = []
    for sorties in routes:
        for sortie in sorties:
            path = [depot] + sortie + [depot]
            assert sum(dist[a, b] for a, b in zip(path, path[1:])) <= p.range_m
            seen += sortie
    assert sorted(seen) == sorted(tasks)


@pytest.mark.parametrize("method", ["bilevel-gls", "bilevel-ts", "bilevel-sa"])
@pytest.mark.parametrize("uavs,ugvs", [(1, 1), (2, 1), (2, 2), (4, 2)])
def test_every_bilevel_plan_passes_the_simulator(method, uavs, ugvs):
    inst = generate(10, 5, uavs, ugvs, seed=20 + uavs + ugvs)
    plan = registry.plan(inst, method, time_limit=0.6)
    result = simulate(inst, plan)
    assert result.feasible, result.violations[:3]
    assert plan.mission_time_s == pytest.approx(result.mission_time_s, abs=0.1)
    assert plan.planner["method"] == method
    assert "fallback" not in plan.planner, plan.planner


def test_bilevel_on_larger_teams_and_distributions():
    for (a, g, u, v, dist) in [(20, 8, 5, 3, "gaussian"), (20, 8, 6, 4, "rayleigh")]:
        inst = generate(a, g, u, v, dist, seed=7)
        plan = plan_bilevel(inst, "gls", time_limit=1.0)
        result = simulate(inst, plan)
        assert result.feasible, result.violations[:3]
        assert "fallback" not in plan.planner


def test_bilevel_without_local_search_is_the_paper_structure_and_feasible():
    inst = generate(15, 5, 2, 1, seed=11)
    plan = plan_bilevel(inst, "ts", time_limit=1.0, improve=False)
    result = simulate(inst, plan)
    assert result.feasible
    assert "improved_from_s" not in plan.planner
    # the UGV drives the set-cover stops in TSP order and only recharges there
    stops = set(plan.planner["stops"])
    assert {s.point for s in plan.ugvs["ugv0"]} <= stops


def test_bilevel_falls_back_to_greedy_and_says_so(monkeypatch):
    from coroute_ros.heuristics import bilevel

    def broken(*a, **k):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(bilevel, "_solve_once", broken)
    inst = generate(8, 4, 1, 1, seed=1)
    plan = bilevel.plan_bilevel(inst, "gls", time_limit=0.5)
    assert simulate(inst, plan).feasible
    assert "greedy-construct" in plan.planner["fallback"]
    assert "solver exploded" in plan.planner["fallback"]


def test_bad_options_are_input_errors():
    inst = generate(5, 3, seed=0)
    with pytest.raises(InputError):
        plan_bilevel(inst, "annealing-ish", time_limit=1.0)
    with pytest.raises(InputError):
        plan_bilevel(inst, "gls", time_limit=-1)


def _mid_mission(inst, cut):
    return frozen_mid_mission(inst, cut)


@pytest.mark.parametrize("seed,cut,uavs,ugvs", [(1, 0.3, 1, 1), (2, 0.5, 2, 1), (3, 0.6, 2, 2), (4, 0.4, 4, 2)])
def test_bilevel_replans_from_a_mid_mission_state(seed, cut, uavs, ugvs):
    inst = generate(15, 6, uavs, ugvs, seed=seed)
    mid, t_cut = _mid_mission(inst, cut)
    plan = plan_bilevel(mid, "gls", time_limit=0.6)
    result = simulate(mid, plan)
    assert result.feasible, (plan.planner, result.violations[:3])
    assert result.mission_time_s >= t_cut
    assert "fallback" not in plan.planner, plan.planner


def test_coroute_plan_runs_the_bilevel_methods(tmp_path, capsys):
    from coroute_ros.cli.main import main
    from coroute_ros.problem.instance import Instance
    from coroute_ros.simulation.plan import Plan

    inst_path, plan_path = tmp_path / "i.json", tmp_path / "p.json"
    generate(10, 4, 2, 1, seed=9).save(inst_path)
    assert main(["plan", str(inst_path), "--method", "bilevel-sa", "--time-limit", "0.5", "-o", str(plan_path)]) == 0
    assert "bilevel-sa mission time" in capsys.readouterr().out
    assert main(["check", str(inst_path), str(plan_path)]) == 0
    plan = Plan.load(plan_path)
    assert simulate(Instance.load(inst_path), plan).feasible


def test_ugv_routing_without_a_solver_solution_still_splits_every_stop(monkeypatch):
    from ortools.constraint_solver import pywrapcp

    monkeypatch.setattr(pywrapcp.RoutingModel, "SolveWithParameters", lambda self, params: None)
    inst = generate(10, 9, seed=2)
    stops = [int(inst.tasks[g].road_node) for g in inst.ground_indices]
    depot_node = inst.task(inst.depot).road_node
    routes = route_ugvs(inst.roads.distances, [depot_node] * 3, stops, ugv_speed=4.5, time_limit=0.1)
    assert sorted(k for r in routes for k in r) == list(range(len(stops)))


def test_greedy_set_cover_covers_every_task():
    from coroute_ros.heuristics.set_cover import coverage_matrix, greedy_set_cover

    inst = generate(40, 12, seed=8)
    radius = cover_radius_m(inst)
    tasks, cands = np.arange(len(inst.tasks)), [int(g) for g in inst.ground_indices]
    depot = inst.index(inst.depot)
    stops = greedy_set_cover(coverage_matrix(inst.flight_distances, tasks, cands, radius), cands, [depot])
    assert depot in stops
    assert (inst.flight_distances[np.ix_(tasks, stops)].min(axis=1) <= radius).all()
