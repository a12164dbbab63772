"""The timing kernel (problem/rules.py): hand-computed rules, the linear recharge model through
the simulator and every planner, and the parameters that select it."""
import dataclasses

import pytest

from builders import PARAMS, plan_doc, tiny_doc, tiny_instance
from coroute_ros.problem.errors import InstanceError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import Instance
from coroute_ros.problem.params import VehicleParams
from coroute_ros.simulation.plan import Plan, recharge, visit
from coroute_ros.problem.rules import BATTERY_SLACK_J, Rules, pair_recharges, rules_of
from coroute_ros.simulation.simulator import simulate

LINEAR = {"recharge_model": "linear"}


def rules(**params):
    return Rules(VehicleParams(**{**PARAMS, **params}))


def test_legs_drives_and_battery():
    r = rules()  # 10 m/s, 0.1 J/m, UGV 5 m/s
    assert r.flight_s(3000.0) == 300.0 and r.energy_j(3000.0) == 300.0 and r.drive_s(2000.0) == 400.0
    assert r.battery_ok(0.0) and r.battery_ok(-BATTERY_SLACK_J) and not r.battery_ok(-2 * BATTERY_SLACK_J)
    assert r.range_left_m(1000.0) == pytest.approx(10000.0)


def test_fixed_recharge_starts_when_both_are_there_and_ignores_the_battery():
    r = rules()
    assert r.recharge(600.0, 400.0, 0.0) == (600.0, 700.0)  # the UGV waits for the UAV
    assert r.recharge(300.0, 1000.0, 999.0) == (1000.0, 1100.0)  # the UAV waits for the UGV
    assert r.longest_recharge_s == 100.0


def test_linear_recharge_lasts_the_fraction_to_refill_at_least_the_minimum():
    r = rules(**LINEAR, recharge_min_s=20.0)
    assert r.recharge_duration(400.0) == pytest.approx(60.0)  # 60 % of the battery to refill
    assert r.recharge_duration(0.0) == pytest.approx(100.0)  # empty: the full recharge_s
    assert r.recharge_duration(-BATTERY_SLACK_J) == pytest.approx(100.0)  # never beyond it
    assert r.recharge_duration(900.0) == pytest.approx(20.0)  # 10 s by the fraction, 20 s at least
    assert r.recharge_duration(1000.0) == pytest.approx(20.0)
    assert r.recharge(500.0, 520.0, 400.0) == pytest.approx((520.0, 580.0))
    assert rules(**LINEAR, recharge_min_s=150.0).longest_recharge_s == 150.0


def test_start_airborne_rule():
    r = rules()
    assert not r.must_land_at_start(True, 1000.0)
    assert r.must_land_at_start(False, 1000.0)  # in the air
    assert r.must_land_at_start(True, 999.0)  # on the ground, partly drained
    assert not r.must_land_at_start(True, 1000.0 - BATTERY_SLACK_J / 2)


def test_pairing_matches_kth_with_kth_and_names_what_is_left_over():
    uavs = {"uav0": [visit("a0"), recharge("g1", "ugv0"), recharge("g0", "ugv0")],
            "uav1": [recharge("g0", "ugv0")]}
    ugvs = {"ugv0": [recharge("g1", "uav0"), recharge("g1", "uav0")]}
    pairs, problems = pair_recharges(uavs, ugvs)
    assert pairs == {("uav0", 1): ("ugv0", 0), ("uav0", 2): ("ugv0", 1)}
    assert problems == [("mismatch", "uav0", 2, "ugv0", 1), ("uav_unmatched", "uav1", 0, "ugv0")]
    _, problems = pair_recharges({"uav0": []}, {"ugv0": [recharge("g0", "uav0")]})
    assert problems == [("ugv_unmatched", "ugv0", 0, "uav0")]


def test_rules_of_follows_the_instance_params():
    inst = tiny_instance()
    assert rules_of(inst) is rules_of(inst)
    lin = dataclasses.replace(inst, params=dataclasses.replace(inst.params, recharge_model="linear"))
    assert rules_of(lin).recharge_model == "linear" and rules_of(inst).recharge_model == "fixed"


# ---- the linear model through the simulator ----------------------------------------------------
def test_simulator_times_a_linear_recharge_by_the_battery_left():
    """3 km out to a0 and back: 600 J of the 1000 J used, so 60 % of recharge_s (100 s) = 60 s;
    with recharge_min_s 80 s, 80 s."""
    plan = {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}, {"visit": "g1"},
                     {"recharge": "g1", "ugv": "ugv0"}]}
    ugv = {"ugv0": [{"recharge": "g0", "uav": "uav0"}, {"recharge": "g1", "uav": "uav0"}]}
    for minimum, first_end in ((0.0, 660.0), (80.0, 680.0)):
        inst = tiny_instance(params={**LINEAR, "recharge_min_s": minimum})
        r = simulate(inst, Plan.from_dict(plan_doc(plan, ugv)))
        assert r.feasible, r.violations
        land = r.timelines["uav0"][1]
        assert (land.start_s, land.end_s) == pytest.approx((600.0, first_end))
        # then 2 km to g1 (200 s, 200 J: 20 s by the fraction); the UGV drives 400 s from first_end
        second = r.timelines["uav0"][3]
        assert second.start_s == pytest.approx(first_end + 400.0)
        assert second.end_s == pytest.approx(first_end + 400.0 + max(minimum, 20.0))


def test_linear_queue_on_one_ugv():
    """uav1 (short hop, 200 J) lands first at 200 s: 20 s; uav0 lands at 600 s with 400 J: 60 s."""
    inst = tiny_instance(aerial=((0.0, 3000.0), (0.0, -1000.0)), uavs=("uav0", "uav1"), params=LINEAR)
    r0, r1 = {"recharge": "g0", "ugv": "ugv0"}, {"recharge": "g0", "ugv": "ugv0"}
    plan = plan_doc({"uav0": [{"visit": "a0"}, r0], "uav1": [{"visit": "a1"}, r1, {"visit": "g1"},
                                                             {"recharge": "g1", "ugv": "ugv0"}]},
                    {"ugv0": [{"recharge": "g0", "uav": "uav1"}, {"recharge": "g0", "uav": "uav0"},
                              {"recharge": "g1", "uav": "uav1"}]})
    r = simulate(inst, Plan.from_dict(plan))
    assert r.feasible, r.violations
    assert (r.timelines["uav1"][1].start_s, r.timelines["uav1"][1].end_s) == pytest.approx((200.0, 220.0))
    assert (r.timelines["uav0"][1].start_s, r.timelines["uav0"][1].end_s) == pytest.approx((600.0, 660.0))
    # uav1 reaches g1 at 420 s, the UGV at 660 + 400 s; 200 J used: 20 s
    assert r.mission_time_s == pytest.approx(1080.0)


# ---- parameters ------------------------------------------------------------------------------------
def test_recharge_model_parameters_are_validated_and_round_trip():
    with pytest.raises(InstanceError, match="params.recharge_model"):
        Instance.from_dict(tiny_doc(params={"recharge_model": "quadratic"}))
    with pytest.raises(InstanceError, match="params.recharge_min_s"):
        Instance.from_dict(tiny_doc(params={"recharge_min_s": -1.0}))
    with pytest.raises(InstanceError, match="params.recharge_min_s"):
        Instance.from_dict(tiny_doc(params={"recharge_min_s": "soon"}))
    fixed = tiny_instance()
    assert "recharge_model" not in fixed.to_dict()["params"]  # fixed-model files stay as they were
    lin = tiny_instance(params={**LINEAR, "recharge_min_s": 30.0})
    again = Instance.from_dict(lin.to_dict())
    assert again.params == lin.params and again.params.recharge_model == "linear"


# ---- every planner honours the linear model ----------------------------------------------------------
def linear_instance(aerial, ground, uavs, ugvs, seed, minimum=180.0):
    inst = generate(aerial, ground, uavs, ugvs, seed=seed)
    params = dataclasses.replace(inst.params, recharge_model="linear", recharge_min_s=minimum)
    return Instance.from_dict({**inst.to_dict(), "params": params.to_dict()})


@pytest.mark.parametrize("method,options", [("greedy-construct", {}), ("bilevel-ts", {"time_limit": 0.6}),
                                            ("drl", {"samples": 32}), ("drl-greedy", {}),
                                            ("drl-mf", {"samples": 16})])
def test_planners_plan_linear_instances_feasibly(method, options):
    """The shipped policy was trained on the fixed model; it plans linear instances without
    retraining (the env times them by the rule), and no planner falls back."""
    from coroute_ros.methods.registry import plan as run

    for inst in (linear_instance(15, 5, 2, 1, 31), linear_instance(20, 8, 2, 2, 32)):
        plan = run(inst, method, **options)
        r = simulate(inst, plan)
        assert r.feasible, (method, [str(v) for v in r.violations[:2]])
        assert "fallback" not in plan.planner, plan.planner
        assert r.mission_time_s == pytest.approx(plan.mission_time_s, abs=0.1)


def test_linear_recharges_are_never_longer_than_fixed_ones_on_the_same_plan():
    """A plan's recharges under the linear model (minimum below recharge_s) are each at most
    recharge_s, so the same sequences finish no later."""
    from coroute_ros.planners.greedy_construct import plan_greedy_construct

    fixed = generate(30, 10, 2, 2, seed=33)
    lin = linear_instance(30, 10, 2, 2, 33, minimum=60.0)
    plan = plan_greedy_construct(fixed)
    r_fixed, r_lin = simulate(fixed, plan), simulate(lin, plan, check_claim=False)
    assert r_fixed.feasible and r_lin.feasible
    assert r_lin.mission_time_s < r_fixed.mission_time_s
    for tl in r_lin.timelines.values():
        for t in tl:
            if t.action == "recharge":
                assert 60.0 - 1e-9 <= t.end_s - t.start_s <= fixed.params.recharge_s + 1e-9
