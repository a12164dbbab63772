"""A disturbed world in the simulated fleet (mission/disturbance.py): hand-computed legs on the tiny
line instance (10 m/s, 0.1 J/m, 1000 J, UGV 5 m/s, recharge 100 s), the presets and their refusals,
and a world that replays the same from its seed."""
import dataclasses
import math

import pytest

from builders import plan_doc, tiny_instance
from coroute_ros.mission.disturbance import PRESETS, Disturbance, World, describe, parse_disturbance
from coroute_ros.mission.simulated_fleet import Fleet, fleet_from_dict, fleet_to_dict
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import Plan

OUT_AND_BACK = ({"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}]},
                {"ugv0": [{"recharge": "g0", "uav": "uav0"}]})


def run(inst, plan, world):
    f = Fleet(inst, plan, world=world)
    events = []
    for _ in range(100):
        evs = f.advance(math.inf)
        events += evs
        if not evs or any(e.type == "routes_done" for e in evs):
            break
    return f, events


def world(**kw):
    return World(Disturbance(**kw), seed=1)


def test_a_steady_headwind_draws_more_and_the_fleet_reports_the_truth():
    # a0 at (0, 3000): 3 km out and back, 600 J in the model; +10 % power: 660 J, landing with 340 J
    inst = tiny_instance()
    f, events = run(inst, Plan.from_dict(plan_doc(*OUT_AND_BACK)), world(uav_power_bias=0.10))
    landed = next(e for e in events if e.type == "landed")
    assert landed.data["battery_j"] == pytest.approx(340.0)
    visit = next(e for e in events if e.type == "visit")
    assert visit.data["battery_j"] == pytest.approx(670.0)  # 330 J for the first 3 km
    recharge = f.executed().timings["uav0"][1]
    assert (recharge["arrive_s"], recharge["end_s"]) == pytest.approx((600.0, 700.0))
    assert f.agents["uav0"].executed[1]["measured"]["leg_j"] == pytest.approx(330.0)
    assert not f.violations


def test_a_slower_ground_speed_flies_longer_and_draws_for_the_longer_time():
    # ground speed -20 %: each 3 km leg takes 375 s and draws 300 / 0.8 = 375 J
    inst = tiny_instance()
    f, events = run(inst, Plan.from_dict(plan_doc(*OUT_AND_BACK)), world(uav_speed_bias=-0.2))
    landed = next(e for e in events if e.type == "landed")
    assert landed.t == pytest.approx(750.0) and landed.data["battery_j"] == pytest.approx(250.0)


def test_a_uav_whose_battery_runs_empty_is_down_where_it_ran_empty():
    # x1.9 power: 570 J a leg; 430 J left for the way back, empty after 430 / 570 of it
    inst = tiny_instance()
    f, events = run(inst, Plan.from_dict(plan_doc(*OUT_AND_BACK)), world(uav_power_bias=0.9))
    down = [e for e in events if e.type == "battery_depleted"]
    assert len(down) == 1 and down[0].agent == "uav0"
    share = 430.0 / 570.0
    assert down[0].t == pytest.approx(300.0 + share * 300.0)
    assert (down[0].data["x"], down[0].data["y"]) == pytest.approx((0.0, 3000.0 * (1 - share)))
    a = f.agents["uav0"]
    assert a.dead and a.lost and a.battery == 0.0
    assert [v["rule"] for v in f.violations] == ["battery"]
    assert f.pose("uav0")[:2] == pytest.approx((0.0, 3000.0 * (1 - share)))


def test_landing_inside_the_reserve_is_a_broken_rule_not_a_loss():
    inst = tiny_instance(params={"battery_reserve": 0.4})  # the plan lands with exactly 400 J in the model
    f, _ = run(inst, Plan.from_dict(plan_doc(*OUT_AND_BACK)), world(uav_power_bias=0.10))
    assert [v["rule"] for v in f.violations] == ["battery_reserve"]
    assert not f.agents["uav0"].dead
    assert f.agents["uav0"].battery == pytest.approx(1000.0)  # recharged


def test_an_aged_battery_holds_less_and_a_recharge_fills_it_to_what_it_holds():
    inst = tiny_instance()
    f, events = run(inst, Plan.from_dict(plan_doc(*OUT_AND_BACK)), world(battery_health=0.9))
    assert next(e for e in events if e.type == "landed").data["battery_j"] == pytest.approx(300.0)
    assert f.agents["uav0"].battery == pytest.approx(900.0)


def test_traffic_slows_the_ugv_and_holds_it_up():
    # the UGV drives 2 km to g1: 400 s in the model; at half speed 800 s, plus its stop
    inst = tiny_instance(aerial=((2000.0, 3000.0),))
    plan = Plan.from_dict(plan_doc({"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
                                   {"ugv0": [{"recharge": "g1", "uav": "uav0"}]}))
    f, events = run(inst, plan, world(ugv_speed_bias=-0.5))
    assert next(e for e in events if e.type == "arrived").t == pytest.approx(800.0)
    f2, events2 = run(inst, plan, world(ugv_speed_bias=-0.5, ugv_stop_probability=1.0, ugv_stop_mean_s=60.0))
    stop = next(e for e in events2 if e.type == "arrived").t - 800.0
    assert stop > 0.0
    # the recharge starts when both are there: the UAV landed at 300 + 300 s
    start = next(e for e in events2 if e.type == "recharge_start")
    assert start.t == pytest.approx(800.0 + stop)


def test_the_same_seed_replays_the_same_world_and_a_restart_goes_on_with_it():
    inst = generate(15, 5, 2, 1, seed=3)
    plan = plan_greedy_construct(inst)
    a, _ = run(inst, plan, World(PRESETS["windy"], seed=5))
    b, _ = run(inst, plan, World(PRESETS["windy"], seed=5))
    c, _ = run(inst, plan, World(PRESETS["windy"], seed=6))
    assert a.executed().to_dict() == b.executed().to_dict() != c.executed().to_dict()
    assert a.executed().planner["world"]["seed"] == 5
    # halfway, saved and restored: the rest of the mission is the one the uninterrupted fleet flew
    f = Fleet(inst, plan, world=World(PRESETS["windy"], seed=5))
    for _ in range(3):
        f.advance(math.inf)
    g = fleet_from_dict(fleet_to_dict(f))
    for _ in range(100):
        evs = g.advance(math.inf)
        if not evs or any(e.type == "routes_done" for e in evs):
            break
    assert g.executed().to_dict()["uavs"] == a.executed().to_dict()["uavs"]
    assert g.executed().mission_time_s == pytest.approx(a.executed().mission_time_s)


def test_the_world_draws_per_agent_whatever_the_order():
    w1, w2 = World(PRESETS["gusty"], 9), World(PRESETS["gusty"], 9)
    first = [w1.uav_leg("uav0"), w1.uav_leg("uav1"), w1.uav_leg("uav0")]
    second = [w2.uav_leg("uav1"), w2.uav_leg("uav0"), w2.uav_leg("uav0")]
    assert first[0] == second[1] and first[2] == second[2] and first[1] == second[0]
    assert World().uav_leg("uav0") == (1.0, 1.0)


def test_windy_draws_five_percent_more_power_on_average_with_ten_percent_noise():
    w = World(PRESETS["windy"], 0)
    powers = [w.uav_leg("uav0")[0] for _ in range(4000)]
    mean = sum(powers) / len(powers)
    sd = math.sqrt(sum((p - mean) ** 2 for p in powers) / len(powers))
    assert mean == pytest.approx(1.05, abs=0.01) and sd == pytest.approx(0.105, abs=0.01)


def test_presets_and_overrides_parse_and_bad_values_are_refused_with_the_field():
    assert parse_disturbance("windy") == PRESETS["windy"] and parse_disturbance("") == PRESETS["none"]
    d = parse_disturbance("windy, battery_health=0.9")
    assert d.battery_health == 0.9 and d.uav_power_bias == PRESETS["windy"].uav_power_bias
    assert describe(d) != "windy" and describe(PRESETS["gusty"]) == "gusty"
    assert parse_disturbance("uav_power_bias=0.03").uav_power_bias == 0.03
    for text, field in [("stormy", "disturbance"), ("windy,battery_health=2", "disturbance.battery_health"),
                        ("uav_power_bias=x", "disturbance.uav_power_bias"), ("wind=1", "disturbance.wind"),
                        ("uav_power_noise=-0.1", "disturbance.uav_power_noise"),
                        ("uav_power_bias=nan", "disturbance.uav_power_bias")]:
        with pytest.raises(InputError) as e:
            parse_disturbance(text)
        assert e.value.field == field, text


def test_the_executed_plan_replays_what_the_world_did_through_the_kernel():
    """coroute check of a disturbed mission: the simulator flies each leg, drive and recharge as the
    fleet measured them, so a landing inside the reserve is a broken rule there too, and the times
    are the executed ones; the model alone would have passed it."""
    from coroute_ros.simulation.simulator import simulate

    inst = tiny_instance(params={"battery_reserve": 0.4})
    f, _ = run(inst, Plan.from_dict(plan_doc(*OUT_AND_BACK)),
               world(uav_power_bias=0.10, ugv_stop_probability=1.0, ugv_stop_mean_s=30.0, recharge_jitter=0.2))
    done = Plan.from_dict(f.executed().to_dict())  # through the file format
    replay = simulate(inst, done)
    broken = [v for v in replay.violations if v.rule != "unvisited"]  # (g1 is never visited in this plan)
    assert [v.rule for v in broken] == ["battery"] and "below the reserve" in broken[0].message
    assert replay.timelines["uav0"][1].battery_j == pytest.approx(340.0)
    assert replay.mission_time_s == pytest.approx(f.executed().mission_time_s)
    model_only = dataclasses.replace(done, measured=None)
    assert not [v for v in simulate(inst, model_only, check_claim=False).violations if v.rule == "battery"]


def test_a_measured_value_that_is_not_a_number_is_refused_with_its_field():
    doc = plan_doc({"uav0": [{"visit": "a0", "measured": {"leg_j": "x"}}, {"recharge": "g0", "ugv": "ugv0"}]},
                   {"ugv0": [{"recharge": "g0", "uav": "uav0", "measured": {"wind": 1}}]})
    with pytest.raises(InputError) as e:
        Plan.from_dict(doc)
    assert e.value.field == "uavs.uav0[0].measured.leg_j"
    doc["uavs"]["uav0"][0]["measured"] = {"leg_j": 1.0}
    with pytest.raises(InputError) as e:
        Plan.from_dict(doc)
    assert e.value.field == "ugvs.ugv0[0].measured.wind"
