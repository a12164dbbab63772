"""The exact reference: hand-computed optima, a brute force over every short plan, and the property
that no other planner beats it (and the lower bound) on tiny instances."""
import itertools
import math

import numpy as np
import pytest
import torch
from builders import tiny_instance

from coroute_ros.exact.label_search import search
from coroute_ros.exact.planner import (one_uav_optimum, one_ugv_lower_bound, plan_exact, plan_lower_bound,
                                       sortie_flight_s)
from coroute_ros.exact.sorties import build_sortie_table
from coroute_ros.methods import registry
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import Plan, recharge, visit
from coroute_ros.simulation.simulator import simulate

torch.set_num_threads(1)
DIAG = math.hypot(2000.0, 3000.0)  # g1 (2000, 0) to a0 (0, 3000)


def _optimum(inst):
    plan = plan_exact(inst)
    result = simulate(inst, plan)
    assert result.feasible, result.violations[:3]
    assert plan.planner["optimal"] is True
    assert plan.planner["lower_bound_s"] == pytest.approx(plan.mission_time_s, abs=0.01)
    return plan, result.mission_time_s


def test_one_sortie_to_the_far_ground_point_when_the_ugv_keeps_up():
    # g0 -> a0 -> land at g1: flight 3000 + DIAG m at 10 m/s; the UGV drives 2000 m at 5 m/s (400 s).
    plan, t = _optimum(tiny_instance())
    assert t == pytest.approx((3000.0 + DIAG) / 10.0 + 100.0, abs=1e-6)
    assert plan.uavs["uav0"] == [visit("a0"), recharge("g1", "ugv0")]
    assert plan.ugvs["ugv0"] == [recharge("g1", "uav0")]


def test_a_slow_ugv_makes_the_uav_fly_over_g1_and_come_home():
    # UGV at 1 m/s: landing at g1 would wait 2000 s for it; g0 -> g1 -> a0 -> g0 flies 2000 + DIAG + 3000.
    plan, t = _optimum(tiny_instance(params={"ugv_speed": 1.0}))
    assert t == pytest.approx((5000.0 + DIAG) / 10.0 + 100.0, abs=1e-6)
    assert plan.uavs["uav0"][-1] == recharge("g0", "ugv0")


def test_a_short_battery_forces_two_sorties():
    # 6.5 km of range: a0 only as a 6 km round trip from g0, then g1 by one more sortie (flown over
    # and back: 400 s + 100 s, or a relocation: max(200, 400) + 100 s); 700 + 500 s either way.
    plan, t = _optimum(tiny_instance(params={"uav_battery_j": 650.0}))
    assert t == pytest.approx(700.0 + 500.0, abs=1e-6)
    assert sum(s.action == "recharge" for s in plan.uavs["uav0"]) == 2


def _brute_force(inst, max_steps):
    """Best simulated mission time over every UAV step list of at most max_steps steps."""
    ground = [t.id for t in inst.tasks if t.is_ground]
    choices = [visit(t.id) for t in inst.tasks if t.id != inst.depot] + [recharge(g, "ugv0") for g in ground]
    best = math.inf
    for n in range(1, max_steps + 1):
        for seq in itertools.product(choices, repeat=n):
            if seq[-1].action != "recharge":
                continue
            ugv = [recharge(s.point, "uav0") for s in seq if s.action == "recharge"]
            result = simulate(inst, Plan("tiny", {"uav0": list(seq)}, {"ugv0": ugv}))
            if result.feasible:
                best = min(best, result.mission_time_s)
    return best


@pytest.mark.parametrize("seed", range(4))
def test_the_optimum_matches_a_brute_force_over_every_short_plan(seed):
    rng = np.random.default_rng(seed)
    aerial = [tuple(rng.uniform(-2500.0, 4500.0, size=2)) for _ in range(2)]
    params = {"uav_battery_j": float(rng.uniform(700.0, 1400.0)), "ugv_speed": float(rng.uniform(1.0, 8.0))}
    try:
        inst = tiny_instance(aerial=aerial, params=params)
    except InputError:  # an aerial point out of reach on this draw
        pytest.skip("unreachable draw")
    plan, t = _optimum(inst)
    assert len(plan.uavs["uav0"]) <= 6  # so the brute force below sees this plan too
    assert _brute_force(inst, 6) == pytest.approx(t, abs=1e-6)


def test_two_uavs_split_the_work_and_queue_at_the_one_ugv():
    # a0 above g1 and a1 below it: each UAV flies g0 -> its task -> g1 (hypot(2000, 3000) + 3000 m)
    # and lands at the same time; the UGV (400 s away) recharges one, then
    # the other. One UAV alone would need two sorties (13.2 km > 10 km of range).
    inst = tiny_instance(aerial=((2000.0, 3000.0), (2000.0, -3000.0)), uavs=("uav0", "uav1"))
    plan = plan_exact(inst)
    result = simulate(inst, plan)
    assert result.feasible and plan.planner["optimal"] is True
    assert result.mission_time_s == pytest.approx((DIAG + 3000.0) / 10.0 + 200.0, abs=1e-6)
    assert all(plan.uavs[u][-1] == recharge("g1", "ugv0") for u in ("uav0", "uav1"))


def test_two_ugvs_recharge_the_two_uavs_at_once():
    # the layout above with a second UGV: both UAVs land at g1 together and each has its own UGV
    # there, so the mission ends one recharge (100 s) after the landing instead of two
    inst = tiny_instance(aerial=((2000.0, 3000.0), (2000.0, -3000.0)), uavs=("uav0", "uav1"), ugvs=("ugv0", "ugv1"))
    plan = plan_exact(inst)
    result = simulate(inst, plan)
    assert result.feasible and plan.planner["optimal"] is True
    assert result.mission_time_s == pytest.approx((DIAG + 3000.0) / 10.0 + 100.0, abs=1e-6)
    assert {plan.uavs[u][-1].partner for u in ("uav0", "uav1")} == {"ugv0", "ugv1"}


@pytest.mark.parametrize("aerial,ground,uavs,seed", [(3, 3, 1, 0), (5, 3, 2, 1), (6, 4, 2, 2), (4, 4, 2, 3)])
def test_a_second_ugv_never_lengthens_the_optimum_and_no_planner_beats_it(aerial, ground, uavs, seed):
    # every plan of the team with one UGV is a plan of the team with two (the second stays at the depot)
    one = plan_exact(generate(aerial, ground, uavs, 1, seed=seed)).mission_time_s
    inst = generate(aerial, ground, uavs, 2, seed=seed)
    _, two = _optimum(inst)
    assert two <= one + 1e-6
    for method, options in [("greedy-construct", {}), ("drl", {"samples": 64}),
                            ("construct-search", {"time_limit": 0.3}), ("bilevel-ts", {"time_limit": 0.5})]:
        result = simulate(inst, registry.plan(inst, method, **options))
        assert result.feasible and two <= result.mission_time_s + 1e-6, method


@pytest.mark.parametrize("seed", range(6))
def test_the_label_setting_search_agrees_with_the_dynamic_program_on_one_uav(seed):
    # two independent algorithms for the same optimum
    inst = generate(3 + seed % 4, 3 + seed % 2, 1, 1, seed=100 + seed)
    table = build_sortie_table(inst, inst.start_visited())
    dp = one_uav_optimum(inst, table).value
    found = search(inst, table, sortie_flight_s(inst, table), math.inf, 60.0)
    assert found.finished
    assert found.value == pytest.approx(dp, abs=1e-6)


@pytest.mark.parametrize("aerial,ground,seed", [(3, 3, 0), (3, 3, 1), (5, 3, 2), (6, 4, 3), (7, 3, 4)])
def test_no_planner_beats_the_optimum_of_one_or_two_uavs(aerial, ground, seed):
    for uavs in (1, 2):
        inst = generate(aerial, ground, uavs, 1, seed=seed)
        _, optimum = _optimum(inst)
        for method, options in [("greedy-construct", {}), ("drl-greedy", {}), ("drl", {"samples": 64}),
                                ("bilevel-ts", {"time_limit": 0.5})]:
            result = simulate(inst, registry.plan(inst, method, **options))
            assert result.feasible
            assert optimum <= result.mission_time_s + 1e-6, (uavs, method)
        if uavs == 2:
            relaxed = one_ugv_lower_bound(inst, build_sortie_table(inst, inst.start_visited()))
            assert 0.0 < relaxed <= optimum + 1e-6


def test_the_lower_bound_holds_without_the_search_and_closes_with_it():
    inst = generate(5, 3, 2, 1, seed=11)
    _, optimum = _optimum(inst)
    closed = plan_lower_bound(inst)
    assert closed.planner["optimal"] is True
    assert closed.planner["lower_bound_s"] == pytest.approx(optimum, abs=0.01)
    cut = plan_lower_bound(inst, time_limit=1e-9)  # the search stops at once: the relaxation alone
    assert simulate(inst, cut).feasible
    assert cut.planner["lower_bound_s"] <= optimum + 1e-6 <= cut.mission_time_s + 1e-6


def test_the_lower_bound_of_a_one_uav_team_is_its_optimum():
    inst = generate(5, 3, 1, 1, seed=7)
    _, optimum = _optimum(inst)
    bounded = plan_lower_bound(inst)
    assert bounded.planner["lower_bound_s"] == pytest.approx(optimum, abs=0.01)
    assert bounded.planner["optimal"] is True


def test_larger_instances_and_other_teams_are_refused_with_the_field_named():
    with pytest.raises(InputError, match="at most 10 task points") as e:
        plan_exact(generate(8, 3, 1, 1, seed=0))
    assert e.value.field == "tasks"
    bounded = plan_lower_bound(generate(3, 3, 2, 2, seed=0))  # every team: the exact search closes it
    assert bounded.planner["optimal"] is True
    assert bounded.planner["lower_bound_s"] == pytest.approx(plan_exact(generate(3, 3, 2, 2, seed=0)).mission_time_s,
                                                             abs=0.01)
    with pytest.raises(InputError) as e:
        plan_exact(generate(6, 4, 3, 1, seed=0), time_limit=1e-9)
    assert e.value.field == "time_limit"


def test_optimality_gaps_are_taken_per_instance_against_the_exact_row():
    from coroute_ros.bench.optimum import gaps

    def row(method, k, minutes, bound=""):
        return {"config": "c", "instance": str(k), "method": method, "status": "ok",
                "mission_time_min": str(minutes), "seconds": "1", "bound_min": str(bound)}

    rows = [row("exact", 0, 100.0, 100.0), row("exact", 1, 200.0, 200.0),
            row("m", 0, 110.0), row("m", 1, 200.0)]
    table = gaps(rows)["c"]
    assert table["reference"] == "optimum"
    assert table["methods"]["m"]["mean"] == pytest.approx(5.0)  # (10 % + 0 %) / 2
    assert table["methods"]["m"]["at_ref"] == pytest.approx(50.0)
    assert table["methods"]["exact"]["max"] == pytest.approx(0.0)


def test_the_optimum_suite_reports_gaps(tmp_path, capsys):
    from coroute_ros.cli.main import main

    out = tmp_path / "opt"
    assert main(["bench", "--suite", "optimum", "--instances", "2", "--configs", "U3G3-uniform-1-1",
                 "--methods", "exact,greedy-construct", "--out", str(out), "--no-progress"]) == 0
    text = (out / "summary.md").read_text()
    assert "## Optimality gap" in text and "| U3G3-uniform-1-1 | optimum | exact | 2 | 0.00 |" in text
    assert (out / "plots" / "optimality_gap.png").exists()


@pytest.mark.parametrize("seed", range(3))
def test_the_one_uav_optimum_under_the_linear_recharge_matches_a_brute_force(seed):
    """One UAV leaves every recharge full, so the dynamic program holds for recharges whose length
    follows the energy used: the same optimum as a brute force over every short plan."""
    rng = np.random.default_rng(10 + seed)
    aerial = [tuple(rng.uniform(-2500.0, 4500.0, size=2)) for _ in range(2)]
    params = {"uav_battery_j": float(rng.uniform(700.0, 1400.0)), "ugv_speed": float(rng.uniform(1.0, 8.0)),
              "recharge_model": "linear", "recharge_min_s": float(rng.uniform(0.0, 60.0))}  # recharge_s is 100
    try:
        inst = tiny_instance(aerial=aerial, params=params)
    except InputError:
        pytest.skip("unreachable draw")
    plan, t = _optimum(inst)
    assert len(plan.uavs["uav0"]) <= 6
    assert _brute_force(inst, 6) == pytest.approx(t, abs=1e-6)
    fixed = tiny_instance(aerial=aerial, params={k: v for k, v in params.items() if not k.startswith("recharge_")})
    assert t < _optimum(fixed)[1] - 1.0  # partial recharges are shorter: the linear rule was used


def test_exact_refuses_the_linear_recharge_model_for_several_uavs_by_name_and_lower_bound_relaxes():
    from coroute_ros.exact.mission_bound import IDEA
    from coroute_ros.problem.params import VehicleParams

    inst = generate(5, 3, 2, 1, seed=2, params=VehicleParams(recharge_model="linear", recharge_min_s=60.0))
    with pytest.raises(InputError) as e:
        registry.get_planner("exact")(inst)
    assert e.value.field == "params.recharge_model"
    bounded = registry.get_planner("lower-bound")(inst)  # the relaxation alone holds for every recharge model
    assert bounded.planner["bound"] == IDEA and bounded.planner["lower_bound_s"] <= bounded.mission_time_s


def test_a_plan_of_the_optimum_suite_with_two_ugvs_does_not_beat_the_optimum():
    # instance 6 of U6G4 2-2 in the optimum suite: drl's plan (75.53 min) beat a search that cut every
    # incomplete label a recharge before the bound, as if the last recharge had to follow on the same UGV
    inst = generate(6, 4, 2, 2, seed=10006)
    drl = simulate(inst, registry.plan(inst, "drl"))
    _, optimum = _optimum(inst)
    assert drl.feasible and optimum <= drl.mission_time_s + 1e-6


def test_the_optimum_within_a_known_plans_time_is_found_or_that_plan_proven_optimal():
    """The searches' exact stage: below greedy-construct's time it finds the optimum; at the optimum's
    time it proves there is nothing shorter; with no time it says it did not finish."""
    from coroute_ros.exact.planner import optimum_within, proves
    from coroute_ros.planners.greedy_construct import plan_greedy_construct

    for team in ((2, 1), (1, 1)):
        inst = generate(6, 4, *team, seed=2)
        assert proves(inst)
        best = plan_exact(inst).mission_time_s
        greedy = plan_greedy_construct(inst).mission_time_s
        assert greedy > best + 1.0  # a bound the optimum beats
        finished, plan = optimum_within(inst, greedy, 30.0)
        assert finished and simulate(inst, plan).feasible and plan.mission_time_s == pytest.approx(best, abs=1e-6)
        assert optimum_within(inst, best, 30.0) == (True, None)
    assert optimum_within(generate(6, 4, 2, 1, seed=2), greedy, 0.0) == (False, None)
    assert not proves(generate(8, 4, 2, 1, seed=2))  # 12 task points: beyond the search
