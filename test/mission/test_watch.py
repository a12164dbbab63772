"""The watch over the fleet (mission/watch.py, mission/coordinator.py): landing forecasts computed by
hand on the tiny line instance (10 m/s, 0.1 J/m, 1000 J), then the coordinator replanning on its
own when a landing is predicted low, when a UAV is down, when the measured world moved, and the
live battery reserve."""
import json

import pytest

from builders import plan_doc, tiny_instance
from coroute_ros.mission.coordinator import MissionCoordinator, PlannerSettings
from coroute_ros.mission.link import EventOutbox
from coroute_ros.mission.measured import RESERVE_Z, UNMEASURED_RESERVE
from coroute_ros.mission.model import MissionModel
from coroute_ros.mission.watch import forecast
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.params import VehicleParams
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate

OUT_AND_BACK = plan_doc({"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}]},
                        {"ugv0": [{"recharge": "g0", "uav": "uav0"}]})


def tiny_forecast(agent, leg_starts=None, committed=None):
    inst = tiny_instance()
    plan = Plan.from_dict(OUT_AND_BACK)
    tl = simulate(inst, plan, check_claim=False).timelines  # lands at g0 at 600 s
    report = {"t": 200.0, "agents": {"uav0": agent}}
    return forecast(inst, plan, tl, report, inst.params, committed or {}, leg_starts)


def test_a_landing_is_forecast_from_the_rate_the_leg_under_way_draws():
    # halfway out at 200 s (the plan: 150 s) with 800 J, after 1500 m from g0 that drew 200 J (0.133 J/m)
    agent = {"x": 0.0, "y": 1500.0, "mode": "flying", "step": 0, "battery_j": 800.0}
    (f,) = tiny_forecast(agent, {"uav0": [0.0, 0.0, 1000.0]})
    assert f.point == "g0"
    assert f.battery_j == pytest.approx(800.0 - 1500.0 * 200.0 / 1500.0 - 3000.0 * 0.1)  # 300 J
    assert f.late_s == pytest.approx(200.0 + 4500.0 / 10.0 - 600.0)  # 50 s late
    # without the leg's start, the whole way at the model's 0.1 J/m
    (g,) = tiny_forecast(agent)
    assert g.battery_j == pytest.approx(800.0 - 4500.0 * 0.1)


def test_the_last_leg_is_forecast_too_and_a_landed_uav_is_not():
    # on its way home (3000 m from g0 at 0.1 J/m) with 500 J: a replan can still turn it to another ground point
    on_the_way_home = {"x": 0.0, "y": 3000.0, "mode": "flying", "step": 1, "battery_j": 500.0}
    (f,) = tiny_forecast(on_the_way_home)
    assert f.point == "g0" and f.battery_j == pytest.approx(500.0 - 3000.0 * 0.1)
    assert f.late_s == pytest.approx(200.0 + 3000.0 / 10.0 - 600.0)
    waiting = {"x": 0.0, "y": 0.0, "mode": "waiting", "step": 1, "battery_j": 400.0}
    assert tiny_forecast(waiting) == []  # landed already
    done = {"x": 0.0, "y": 0.0, "mode": "flying", "step": 2, "battery_j": 400.0}
    assert tiny_forecast(done) == []  # no recharge ahead: nothing to land for
    # a landing the revision took over as committed: its battery is watched, its time (the older prediction's) not
    (c,) = tiny_forecast(on_the_way_home, committed={"uav0": 2})
    assert c.battery_j == pytest.approx(f.battery_j) and c.late_s == 0.0


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def coordinator(**settings):
    clock = Clock()
    c = MissionCoordinator(MissionModel(generate(15, 5, 2, 1, seed=3, params=VehicleParams(battery_reserve=0.2))),
                           PlannerSettings(**{"method": "greedy-construct", **settings}), clock=clock)
    c.hold_wait_s = 0.0
    (job,) = c.start().jobs
    c.run_job(job)
    return c, clock


def state_with(c, t, agents):
    return {"t": t, "revision": c.model.current.number, "agents": agents}


def low_on_the_way(c, share_left: float):
    """uav0 leaving the point before a visit that precedes its first landing, with the battery that
    lands it with `share_left` of its battery at the model's rate."""
    cur = c.model.current
    steps = cur.plan.uavs["uav0"]
    landing = next(i for i, s in enumerate(steps) if s.action == "recharge")
    k = landing - 1
    assert k >= 0 and steps[k].action == "visit"
    inst = cur.instance
    start = inst.task(steps[k - 1].point) if k else inst.task(inst.depot)
    metres = 0.0
    x, y = start.x, start.y
    for s in steps[k:landing + 1]:
        t = inst.task(s.point)
        metres += ((t.x - x) ** 2 + (t.y - y) ** 2) ** 0.5
        x, y = t.x, t.y
    full = inst.params.uav_battery_j
    return {"kind": "uav", "x": start.x, "y": start.y, "mode": "flying", "step": k,
            "battery_j": metres * inst.params.energy_per_m + share_left * full}, cur.timelines["uav0"][k].depart_s


def test_the_watch_replans_at_once_for_a_landing_predicted_under_the_alarm_and_not_again_for_it():
    c, clock = coordinator(reserve_alarm=0.05)
    agent, t = low_on_the_way(c, 0.02)
    clock.now = 0.0
    assert not c.on_fleet_state(state_with(c, t, {"uav0": agent})).jobs  # the fleet's speed is not known yet
    clock.now = 1.0  # a wall second later: it is
    out = c.on_fleet_state(state_with(c, t + 60.0, {"uav0": agent}))
    (job,) = out.jobs
    assert "uav0 is predicted to land" in job.reason and "2.0%" in job.reason
    assert out.syncs[-1]["hold"]["t"] == job.horizon_s > t
    assert c.status()["landing_forecasts"]["uav0"]["battery_share"] == pytest.approx(0.02, abs=1e-3)
    assert not c.on_fleet_state(state_with(c, t + 61.0, {"uav0": agent})).jobs  # planning: no second replan
    c.run_job(job)
    # the same forecast for the same landing: replanned for already
    assert not c.on_fleet_state(state_with(c, t + 62.0, {"uav0": agent})).jobs


def test_a_landing_with_its_margin_or_the_watch_off_starts_no_replan():
    c, clock = coordinator(reserve_alarm=0.05)
    agent, t = low_on_the_way(c, 0.08)
    for dt in (0.0, 1.0):
        clock.now = dt
        assert not c.on_fleet_state(state_with(c, t + dt * 60.0, {"uav0": agent})).jobs
    c, clock = coordinator(reserve_alarm=0.05, watch=False)
    agent, t = low_on_the_way(c, 0.0)
    for dt in (0.0, 1.0):
        clock.now = dt
        assert not c.on_fleet_state(state_with(c, t + dt * 60.0, {"uav0": agent})).jobs


def test_a_uav_that_is_down_is_lost_at_once_and_its_tasks_replanned():
    c, clock = coordinator()
    for dt in (0.0, 1.0):
        clock.now = dt
        c.on_fleet_state(state_with(c, 100.0 + 60.0 * dt, {}))
    link = EventOutbox()
    out = c.on_event(link.add({"t": 160.0, "type": "battery_depleted", "agent": "uav1", "x": 1.0, "y": 2.0,
                               "point": "a3", "step": 1}))
    assert "uav1" in c.model.lost
    (job,) = out.jobs
    assert job.reason == "uav1 down" and any("battery ran empty" in text for _, text in out.logs)


def legs_then_a_recharge(c, factor: float):
    """Four legs drawing `factor` times the model's energy, then a recharge event: its outbox."""
    link = EventOutbox()
    epm = c.model.base.params.energy_per_m
    for k, noise in enumerate((1.0, 1.02, 0.98, 1.0)):
        c.on_event(link.add({"t": 10.0 * k, "type": "visit", "agent": "uav0", "point": "g0", "step": k,
                             "leg_m": 1000.0, "leg_s": 100.0, "leg_j": 1000.0 * epm * factor * noise,
                             "battery_j": 1.0}))
    return c.on_event(link.add({"t": 50.0, "type": "recharge_start", "agent": "uav0", "ugv": "ugv0", "point": "g0",
                                "end_s": 950.0, "step": 4, "ugv_step": 0}))


def test_a_world_that_draws_other_than_planned_replans_at_the_next_recharge_event():
    c, _ = coordinator(energy_margin=0.02)  # planned with 2 % more per metre until the noise is measured
    (job,) = legs_then_a_recharge(c, 1.25).jobs  # a 25 % headwind, past the first reserve: the plan fails
    assert job.horizon_s == 950.0
    # no wind and little noise: the 10 % margin of the first plan is no longer needed, and costs time
    c2, _ = coordinator(energy_margin=0.1)
    (job,) = legs_then_a_recharge(c2, 1.0).jobs
    assert job.horizon_s == 950.0
    # the world the plan was made for (2 % margin; legs drawing 1.0-1.02 of the model with a
    # deviation near 1.6 %, a margin near 1.2 %; the reserve at a floor the noise does not raise):
    # within WORLD_MOVED, nothing to replan for
    c3, _ = coordinator(energy_margin=0.02, battery_reserve=UNMEASURED_RESERVE)
    assert not legs_then_a_recharge(c3, 1.0).jobs


def test_a_noiseless_world_replans_down_to_the_floor_and_a_noisy_one_keeps_what_its_noise_needs():
    calm, _ = coordinator(energy_margin=0.1, battery_reserve=0.03)
    assert calm.model.planning_params().battery_reserve == UNMEASURED_RESERVE  # nothing measured yet
    legs_then_a_recharge(calm, 1.0)
    sd = calm.estimate.sortie_deviation(calm.model.base.params)
    assert RESERVE_Z * sd < 0.03 and calm.model.planning_params(calm.estimate).battery_reserve == 0.03
    noisy, _ = coordinator(energy_margin=0.1, battery_reserve=0.03)
    link = EventOutbox()
    epm = noisy.model.base.params.energy_per_m
    for k, ratio in enumerate((0.8, 1.2, 0.9, 1.1, 1.0, 1.0)):
        noisy.on_event(link.add({"t": 10.0 * k, "type": "visit", "agent": "uav0", "point": "g0", "step": k,
                                 "leg_m": 1000.0, "leg_s": 100.0, "leg_j": 1000.0 * epm * ratio, "battery_j": 1.0}))
    sd = noisy.estimate.sortie_deviation(noisy.model.base.params)
    assert noisy.model.planning_params(noisy.estimate).battery_reserve == pytest.approx(RESERVE_Z * sd)
    assert RESERVE_Z * sd > 0.1


def test_the_battery_reserve_is_live_and_a_reserve_that_leaves_a_task_out_of_reach_is_refused():
    c, _ = coordinator(battery_reserve=0.1)
    assert c.model.base.params.battery_reserve == 0.1
    too_much = c.model.largest_reserve() + 0.01
    assert too_much < 0.5
    with pytest.raises(InputError) as e:
        c.set_battery_reserve(too_much)
    assert e.value.field == "battery_reserve" and "out of reach" in e.value.reason
    assert c.model.base.params.battery_reserve == 0.1  # nothing lost
    with pytest.raises(InputError) as e:
        c.set_battery_reserve(0.5)
    assert e.value.field == "battery_reserve"
    c.set_battery_reserve(0.15)
    assert c.settings.battery_reserve == 0.15 and c.status()["battery_reserve"] == 0.15
    c.submit_tasks(json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial", "x": 7000.0, "y": 8000.0}]}))
    job = c.model.prepare(c.model.current.timelines["uav0"][0].end_s)
    assert job.instance.params.battery_reserve == 0.15


def test_a_mission_whose_tasks_allow_less_keeps_the_largest_reserve_they_allow_and_says_so():
    m = MissionModel(generate(15, 5, 2, 1, seed=3))  # drawn for no reserve: its farthest task allows less than asked
    most = m.largest_reserve()
    assert 0.0 <= most < 0.45
    c = MissionCoordinator(m, PlannerSettings(method="greedy-construct", battery_reserve=most + 0.04))
    assert c.model.base.params.battery_reserve == pytest.approx(most)
    assert any("keeps" in n for n in c.model.notes)
