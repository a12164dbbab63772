"""Replans from what the fleet measured (mission/measured.py), hand-computed on the tiny line
instance (10 m/s, 0.1 J/m, 1000 J): a0 at (0, 3000), out from g0 and back."""
import math

import pytest

from builders import plan_doc, tiny_instance
from coroute_ros.mission.measured import WorldEstimate, measured_state
from coroute_ros.problem.instance import MissionState, UavState
from coroute_ros.problem.params import VehicleParams
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate

PLAN = plan_doc({"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}]},
                {"ugv0": [{"recharge": "g0", "uav": "uav0"}]})


def predicted():
    inst = tiny_instance()
    plan = Plan.from_dict(PLAN)
    res = simulate(inst, plan, check_claim=False)
    # committed: the visit of a0 (the plan predicts it there at 300 s with 700 J)
    state = MissionState(300.0, frozenset({"g0", "a0"}), {"uav0": UavState("a0", 300.0, 700.0)}, {})
    return inst, plan, res.timelines, state


def test_a_uav_behind_and_low_is_planned_from_its_report():
    inst, plan, tl, state = predicted()
    # halfway out at 200 s (the plan said 150 s) with 800 J (the plan said 850 J)
    report = {"t": 200.0, "revision": 1,
              "agents": {"uav0": {"x": 0.0, "y": 1500.0, "mode": "flying", "step": 0, "battery_j": 800.0}}}
    out, notes = measured_state(inst, state, plan, tl, {"uav0": 1}, report, inst.params)
    u = out.uavs["uav0"]
    assert u.battery_j == pytest.approx(800.0 - 1500 * 0.1)  # the rest of the leg at the model's rate
    assert u.ready_s == pytest.approx(350.0)  # 50 s late: there at 200 + 150 s
    assert notes and "+50 s" in notes[0]


def test_the_rest_of_the_committed_legs_are_flown_at_the_measured_rate():
    inst, plan, tl, state = predicted()
    est = WorldEstimate()
    for _ in range(4):  # legs that drew 20 % more per metre at 10 % less ground speed
        est.observe_event({"type": "visit", "agent": "uav0", "leg_m": 1000.0, "leg_s": 1000.0 / 9.0, "leg_j": 120.0})
    params = est.planning_params(inst.params)
    assert params.energy_per_m == pytest.approx(0.12) and params.uav_speed == pytest.approx(9.0)
    report = {"t": 150.0, "revision": 1,
              "agents": {"uav0": {"x": 0.0, "y": 1500.0, "mode": "flying", "step": 0, "battery_j": 850.0}}}
    out, _ = measured_state(inst, state, plan, tl, {"uav0": 1}, report, params)
    assert out.uavs["uav0"].battery_j == pytest.approx(850.0 - 1500 * 0.12)
    assert out.uavs["uav0"].ready_s == pytest.approx(150.0 + 1500 / 9.0)


def test_a_uav_that_recharges_within_its_committed_steps_is_as_full_as_its_battery_holds():
    inst, plan, tl, _ = predicted()
    state = MissionState(700.0, frozenset({"g0", "a0"}), {"uav0": UavState("g0", 700.0, 1000.0)}, {})
    est = WorldEstimate()
    est.observe_event({"type": "recharge_end", "agent": "uav0", "battery_j": 950.0})
    params = est.planning_params(inst.params)
    assert params.uav_battery_j == pytest.approx(950.0)
    report = {"t": 250.0, "revision": 1,
              "agents": {"uav0": {"x": 0.0, "y": 2500.0, "mode": "flying", "step": 0, "battery_j": 700.0}}}
    out, _ = measured_state(inst, state, plan, tl, {"uav0": 2}, report, params)
    assert out.uavs["uav0"].battery_j == pytest.approx(950.0)


def test_a_report_of_another_revision_or_too_few_legs_changes_nothing():
    inst, plan, tl, state = predicted()
    est = WorldEstimate()
    est.observe_event({"type": "visit", "agent": "uav0", "leg_m": 1000.0, "leg_s": 100.0, "leg_j": 150.0})
    assert est.planning_params(inst.params) is inst.params  # one leg: the model stands
    est.observe_event({"type": "visit", "agent": "uav0", "leg_m": "x", "leg_s": 1, "leg_j": 1})  # unreadable: ignored
    assert len(est.legs) == 1
    out, notes = measured_state(inst, state, plan, tl, {"uav0": 1}, {"t": 0.0, "agents": {}}, inst.params)
    assert out.uavs == state.uavs and not notes


def test_the_energy_margin_is_a_sortie_deviation_and_the_prior_until_the_noise_is_measured():
    params = VehicleParams()
    est = WorldEstimate()
    assert est.energy_margin(params, 0.1) == 0.1  # nothing measured: the prior
    epm = params.energy_per_m
    # four legs whose energy per metre is e^-0.1, e^0, e^0, e^0.1 times the model's
    for log_ratio in (-0.1, 0.0, 0.0, 0.1):
        est.observe_event({"type": "visit", "agent": "uav0", "leg_m": 1000.0, "leg_s": 100.0,
                           "leg_j": 1000.0 * epm * math.exp(log_ratio)})
    sd = math.sqrt((0.01 + 0.0 + 0.0 + 0.01) / 3)  # sample deviation of the logs (mean 0)
    assert est.noise(params) == pytest.approx(sd)
    # a sortie of SORTIE_LEGS legs and the mean of 4 legs: sd * sqrt(1/4 + 1/4)
    assert est.energy_margin(params, 0.1) == pytest.approx(sd * math.sqrt(0.5))
    # a world with no noise at all needs no margin once measured
    calm = WorldEstimate()
    for _ in range(4):
        calm.observe_event({"type": "visit", "agent": "uav0", "leg_m": 1000.0, "leg_s": 100.0, "leg_j": 1000.0 * epm})
    assert calm.energy_margin(params, 0.1) == pytest.approx(0.0, abs=1e-9)


def test_the_battery_reserve_is_the_unmeasured_one_until_the_noise_is_measured_then_two_sortie_deviations():
    from coroute_ros.mission.measured import RESERVE_Z, UNMEASURED_RESERVE

    params = VehicleParams()
    est = WorldEstimate()
    assert est.battery_reserve(params, 0.03) == UNMEASURED_RESERVE
    assert est.battery_reserve(params, 0.2) == 0.2  # the floor wins
    epm = params.energy_per_m
    for log_ratio in (-0.2, 0.0, 0.0, 0.2):
        est.observe_event({"type": "visit", "agent": "uav0", "leg_m": 1000.0, "leg_s": 100.0,
                           "leg_j": 1000.0 * epm * math.exp(log_ratio)})
    sd = math.sqrt(0.08 / 3) * math.sqrt(0.5)  # a leg's deviation, over a 4-leg sortie and a mean of 4 legs
    assert est.sortie_deviation(params) == pytest.approx(sd)
    assert est.battery_reserve(params, 0.03) == pytest.approx(RESERVE_Z * sd)
    assert est.battery_reserve(params, 0.3) == 0.3


def test_a_first_plan_made_for_slower_measured_vehicles_is_accepted():
    """Its mission time is the measured vehicles'; the model's replay of the whole mission must not
    hold it to the model's own (a UAV 2 % slower than rated ends later than the model says)."""
    import dataclasses

    from coroute_ros.mission.model import MissionModel
    from coroute_ros.planners.greedy_construct import plan_greedy_construct
    from coroute_ros.problem.generator import generate

    class MeasuredModel(MissionModel):
        def planning_params(self, estimate=None, notes=None):
            return dataclasses.replace(self.base.params, uav_speed=0.98 * self.base.params.uav_speed)

    m = MeasuredModel(generate(8, 4, 2, 1, seed=3))
    job = m.initial_job()
    assert job.measured and job.instance.params.uav_speed < m.base.params.uav_speed
    plan = plan_greedy_construct(job.instance)
    rev = m.accept(job, plan, 0.0, "greedy-construct")
    assert rev.mission_time_s == pytest.approx(plan.mission_time_s)  # the measured vehicles' time
    assert m.current is rev
