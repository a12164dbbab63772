"""The battery reserve (docs/PROBLEM.md section 5): every landing keeps `battery_reserve` of the
battery. Hand-computed cases on the tiny line instance (1000 J, 0.1 J/m), then every planner held
to the rule on generated instances, and the margin it buys against a stronger power draw."""
import dataclasses
import math

import numpy as np
import pytest

from builders import plan_doc, tiny_doc, tiny_instance
from coroute_ros.methods import registry
from coroute_ros.problem.errors import InstanceError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import Instance
from coroute_ros.problem.params import VehicleParams
from coroute_ros.simulation.plan import Plan
from coroute_ros.problem.rules import BATTERY_SLACK_J, rules_of
from coroute_ros.simulation.simulator import simulate


def run(inst, uavs, ugvs):
    return simulate(inst, Plan.from_dict(plan_doc(uavs, ugvs)))


def test_the_kernel_keeps_the_reserve():
    r = rules_of(tiny_instance(params={"battery_reserve": 0.25}))
    assert r.reserve_j == pytest.approx(250.0)
    assert r.battery_ok(250.0) and r.battery_ok(250.0 - BATTERY_SLACK_J / 2) and not r.battery_ok(249.9)
    assert r.range_left_m(1000.0) == pytest.approx(7500.0)  # 750 J above the reserve at 0.1 J/m
    assert r.usable_range_m == pytest.approx(7500.0) and r.task_radius_m == pytest.approx(3750.0)
    assert rules_of(tiny_instance()).reserve_j == 0.0


def test_the_kernel_says_which_tasks_are_within_reach():
    """1000 J at 0.1 J/m, a 25 % reserve: 7.5 km usable, so a task may lie 3.75 km from its nearest
    ground point (a margin takes from that); a task 3 km out allows a reserve of 1 - 6 km x 0.1 / 1000
    = 40 %, and it is just reached with no reserve at 1000 J / 6 km = 0.1667 J/m."""
    r = rules_of(tiny_instance(params={"battery_reserve": 0.25}))
    assert r.within_reach(3750.0) and not r.within_reach(3750.01)
    assert r.within_reach(3700.0, margin_m=50.0) and not r.within_reach(3700.01, margin_m=50.0)
    assert r.within_reach(np.array([1000.0, 4000.0])).tolist() == [True, False]
    assert r.largest_reserve(3000.0) == pytest.approx(0.4) and r.largest_reserve(6000.0) == 0.0
    assert r.reaching_energy_per_m(3000.0) == pytest.approx(1000.0 / 6000.0)


def test_a_landing_on_the_reserve_passes_and_one_below_it_breaks_the_rule():
    # a0 at (0, 3000): out and back from g0 is 6 km, 600 J, landing with 400 J
    on_limit = tiny_instance(aerial=((0.0, 3000.0),), params={"battery_reserve": 0.4})
    back = run(on_limit, {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}, {"visit": "g1"},
                                   {"recharge": "g0", "ugv": "ugv0"}]},
               {"ugv0": [{"recharge": "g0", "uav": "uav0"}, {"recharge": "g0", "uav": "uav0"}]})
    assert back.feasible, [str(v) for v in back.violations]
    assert back.timelines["uav0"][1].battery_j == pytest.approx(400.0)
    # a0 then g1 at (2000, 0): 3000 + 3605.55 m, 660.6 J, landing with 339.4 J < 400 J
    over = run(on_limit, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
               {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
    battery = [v for v in over.violations if v.rule == "battery"]
    assert len(battery) == 1 and "below the reserve" in battery[0].message and "339.4 J left" in battery[0].message
    # the same plan without a reserve breaks no battery rule
    free = run(tiny_instance(aerial=((0.0, 3000.0),)), {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
               {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
    assert not [v for v in free.violations if v.rule == "battery"]


def test_a_task_beyond_the_reserved_round_trip_is_refused_naming_it():
    # 3000 m from g0: a round trip keeping 45 % flies at most 2 x 2750 m
    with pytest.raises(InstanceError) as e:
        tiny_instance(aerial=((0.0, 3000.0),), params={"battery_reserve": 0.45})
    assert e.value.field == "tasks[2]" and "45% battery reserve" in e.value.reason and "2750" in e.value.reason


@pytest.mark.parametrize("value", [-0.01, 0.5, 0.9, "0.1", True, math.nan, math.inf])
def test_a_reserve_out_of_range_is_refused_with_the_field(value):
    with pytest.raises(InstanceError) as e:
        Instance.from_dict(tiny_doc(params={"battery_reserve": value}))
    assert e.value.field == "params.battery_reserve"


def test_files_without_a_reserve_read_and_write_as_they_did():
    doc = tiny_instance().to_dict()
    assert "battery_reserve" not in doc["params"]
    with_reserve = tiny_instance(params={"battery_reserve": 0.1}).to_dict()
    assert with_reserve["params"]["battery_reserve"] == 0.1
    assert Instance.from_dict(with_reserve).params.battery_reserve == 0.1
    assert VehicleParams().with_reserve(0.2).battery_reserve == 0.2
    with pytest.raises(InstanceError):
        VehicleParams().with_reserve(0.6)


def test_a_generated_scenario_shrinks_to_what_the_reserve_reaches():
    for reserve in (0.1, 0.3):
        inst = generate(45, 15, 2, 1, seed=3, params=VehicleParams(battery_reserve=reserve))
        nearest = inst.flight_distances[:, inst.ground_indices].min(1)
        assert nearest.max() <= rules_of(inst).task_radius_m


def lowest_landing_j(inst, plan) -> float:
    res = simulate(inst, plan)
    assert res.feasible, [str(v) for v in res.violations[:3]]
    return min(t.battery_j for name in inst.team.uavs for t in res.timelines[name] if t.action == "recharge")


def stronger_draw(inst, factor: float):
    """The instance as flown by UAVs that draw `factor` times the power (no reserve kept)."""
    p = dataclasses.replace(inst.params, uav_power_w=inst.params.uav_power_w * factor, battery_reserve=0.0)
    return dataclasses.replace(inst, params=p)


CASES = [  # (method, options, instance)
    ("greedy-construct", {}, (15, 5, 2, 1)),
    ("bilevel-ts", {"time_limit": 3.0}, (15, 5, 2, 1)),
    ("exact", {}, (6, 3, 1, 1)),
    ("drl", {"samples": 64}, (15, 5, 2, 2)),
    ("drl-greedy", {}, (15, 5, 2, 1)),
]


@pytest.mark.parametrize("method,options,size", CASES, ids=[c[0] for c in CASES])
def test_every_planner_keeps_the_reserve_and_survives_the_draw_it_covers(method, options, size):
    """Each planner, on its own (no fallback), plans instances flown with reserves of 5-25 %: every
    landing keeps the reserve, and the plan survives a uniform extra draw of r / (1 - r)."""
    rng = np.random.default_rng(7)
    for k in range(3):
        reserve = float(rng.choice([0.05, 0.15, 0.25]))
        inst = generate(*size, seed=40 + k, params=VehicleParams(battery_reserve=reserve))
        plan = registry.get_planner(method)(inst, **options)
        assert "fallback" not in plan.planner, plan.planner.get("fallback")
        assert lowest_landing_j(inst, plan) >= rules_of(inst).floor_j
        survived = simulate(stronger_draw(inst, 1.0 / (1.0 - reserve)), plan, check_claim=False)
        assert not [v for v in survived.violations if v.rule == "battery"], [str(v) for v in survived.violations]


def test_without_the_reserve_the_plans_fly_closer_to_empty():
    """The reserve is what keeps the margin: the same instances planned without it land lower."""
    lows = {}
    for reserve in (0.0, 0.2):
        lows[reserve] = min(lowest_landing_j(inst, registry.get_planner("greedy-construct")(inst))
                            for inst in (generate(15, 5, 2, 1, seed=s, params=VehicleParams(battery_reserve=reserve))
                                         for s in range(3)))
    full = VehicleParams().uav_battery_j
    assert lows[0.2] >= 0.2 * full - 1e-6 > lows[0.0]
