"""A UAV turned around in the air (mission/model.py `_turns`, mission/simulated_fleet.py): hand-computed
on the tiny line instance (10 m/s, 0.1 J/m, 1000 J, a 10 % reserve), uav0 out from g0 to a0 at
(0, 3000) and on to land at g1 (2000, 0), 3605.55 m from a0, its first leg drawing twice the model
(0.2 J/m); then a seeded gusty mission that lost a UAV without the turn and does not with it."""
import dataclasses
import math

import pytest

from builders import plan_doc, tiny_instance
from coroute_ros.bench import disturbances
from coroute_ros.bench.in_process import InProcessMission
from coroute_ros.mission.simulated_fleet import Fleet, keeps_history
from coroute_ros.mission.model import MissionModel
from coroute_ros.problem.instance import UgvState
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate

OUT_AND_ON = plan_doc({"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
                      {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
A0_TO_G1_M = 3605.551275463989
HORIZON_S = 160.0


def gust_on_the_first_leg(fleet):
    """The world draws twice the model's power on each UAV's first leg, the model after it."""
    legs = {}

    def uav_leg(agent):
        legs[agent] = legs.get(agent, 0) + 1
        return (2.0, 1.0) if legs[agent] == 1 else (1.0, 1.0)
    fleet.world.uav_leg = uav_leg


def flying_out():
    """(model, fleet) at 100 s: uav0 1000 m out towards a0 with 800 J; ugv0 driving to g1 (there at 400 s)."""
    inst = tiny_instance(params={"battery_reserve": 0.1})
    model = MissionModel(inst)
    model.accept(model.initial_job(), Plan.from_dict(OUT_AND_ON), 0.0, "hand")
    cur = model.current
    fleet = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    gust_on_the_first_leg(fleet)
    fleet.advance(100.0)
    return model, fleet


def report_of(fleet, revision):
    return {**fleet.state_report(), "revision": revision, "leg_starts": {"uav0": [0.0, 0.0, 1000.0]}}


def test_a_uav_that_cannot_fly_its_committed_legs_is_planned_from_a_waypoint_where_it_will_be():
    model, fleet = flying_out()
    report = report_of(fleet, 1)
    assert report["agents"]["uav0"] == {"kind": "uav", "x": 0.0, "y": 1000.0, "mode": "flying", "step": 0,
                                        "steps": 2, "battery_j": 800.0, "vx": 0.0, "vy": 10.0}
    job = model.prepare(HORIZON_S, report)
    # the UGV has left for the landing (at 0 s), which commits it: the UAV would land at g1 with 800 - 2000 m
    # x 0.2 J/m - 360.6 J = 39.4 J, inside the 100 J reserve
    (w,) = job.waypoints
    assert w == "uav0_waypoint_2"
    waypoint = job.instance.task(w)
    assert (waypoint.kind, waypoint.x, waypoint.y) == ("aerial", 0.0, 1600.0)  # 1000 m + 10 m/s x 60 s
    u = job.instance.state.uavs["uav0"]
    assert (u.at, u.ready_s) == (w, HORIZON_S)
    assert u.battery_j == pytest.approx(800.0 - 600.0 * 0.2)  # 680 J: the leg's own rate to the waypoint
    assert job.instance.state.visited == {"g0", w}  # a0 is open again
    assert job.instance.state.ugvs["ugv0"] == UgvState(2, 400.0)  # released at g1, where it gets at 400 s
    assert job.counts == {"uav0": 1, "ugv0": 0}
    assert any("uav0 is turned around in the air: its leg to a0 ends at waypoint uav0_waypoint_2" in n
               for n in job.notes)
    # from there a0 (1400 m) and g1, at the model's rate
    rev = model.accept(job, Plan.from_dict(OUT_AND_ON), 0.0, "hand")
    assert [s.point for s in rev.plan.uavs["uav0"]] == [w, "a0", "g1"]
    assert rev.committed == {"uav0": 1, "ugv0": 0} and rev.new_tasks == ()
    assert model.counts()["tasks"] == 3  # g0, g1, a0: the waypoint is no task to serve


def test_the_fleet_ends_the_leg_under_way_at_the_waypoint_and_the_executed_mission_checks():
    model, fleet = flying_out()
    rev = model.accept(model.prepare(HORIZON_S, report_of(fleet, 1)), Plan.from_dict(OUT_AND_ON), 0.0, "hand")
    fleet.advance(HORIZON_S, before=True)
    assert fleet.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number) == []
    events = fleet.advance(HORIZON_S)
    (visit,) = [e for e in events if e.type == "visit"]
    assert (visit.t, visit.data["point"]) == (pytest.approx(HORIZON_S), "uav0_waypoint_2")
    # 1600 of the leg's 3000 m, at its own 0.1 s/m and 0.2 J/m
    assert visit.data["leg_m"] == pytest.approx(1600.0) and visit.data["leg_s"] == pytest.approx(HORIZON_S)
    assert visit.data["leg_j"] == pytest.approx(320.0) and visit.data["battery_j"] == pytest.approx(680.0)
    while not fleet.done():
        fleet.advance(fleet.next_event_time())
    assert fleet.violations == []
    executed = fleet.executed_for_check()
    assert [s.point for s in executed.uavs["uav0"]] == [
        "uav0_waypoint_2", "a0", "g1"]
    res = simulate(fleet.instance, executed)
    assert res.feasible, res.violations
    # a0 at 160 + 140 s, g1 360.6 s later with 680 - 140 - 360.6 = 179.4 J, then the 100 s recharge
    assert res.mission_time_s == pytest.approx(300.0 + A0_TO_G1_M / 10.0 + 100.0)
    assert res.timelines["uav0"][2].battery_j == pytest.approx(680.0 - 140.0 - A0_TO_G1_M * 0.1)


def test_the_fleet_refuses_a_waypoint_where_the_uav_will_not_be():
    model, fleet = flying_out()
    rev = model.accept(model.prepare(HORIZON_S, report_of(fleet, 1)), Plan.from_dict(OUT_AND_ON), 0.0, "hand")
    off = rev.instance.with_state(None, tasks=[dataclasses.replace(t, x=10.0) if t.id == "uav0_waypoint_2" else t
                                               for t in rev.instance.tasks])
    problems = fleet.load(off, rev.plan, rev.effective_s, rev.committed, rev.number)
    assert [p["rule"] for p in problems] == ["plan_rewrites_history"] and fleet.revision == 1  # 10 m off
    fleet.advance(HORIZON_S + 5.0)  # past the horizon: it has flown by the waypoint
    problems = fleet.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number)
    assert [p["rule"] for p in problems] == ["plan_rewrites_history"] and fleet.revision == 1
    # the planner reads the fleet's state by the same rule: the turn stands while the fleet can still make it
    old, new = Plan.from_dict(OUT_AND_ON).uavs["uav0"], rev.plan.uavs["uav0"]
    assert not keeps_history("uav", "flying", 0, old, new)
    assert keeps_history("uav", "flying", 0, old, new, lambda waypoint: True)
    assert not keeps_history("uav", "flying", 0, old, new, lambda waypoint: False)


def test_a_gusty_mission_that_lost_a_uav_turns_it_around_in_the_air_and_loses_none(monkeypatch):
    # uav1 flies a6 -> a0 when the watch forecasts its landing at g2 at 3.8 %; a0 was committed, and from
    # there it ran empty a minute before g2. Turned around, it lands, and the executed mission checks.
    drawn = disturbances.mission_instance(15, 5, 2, 1, 10000)
    settings = disturbances.sweep_settings("greedy-construct", {}, 0.03, True)
    flown = []

    class Recorded(InProcessMission):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            flown.append(self)
    monkeypatch.setattr(disturbances, "InProcessMission", Recorded)
    with monkeypatch.context() as m:
        m.setattr(MissionModel, "_turns", lambda *args: {})
        assert disturbances.run_mission(*drawn, "gusty", 0, settings).uavs_lost == 1
    o = disturbances.run_mission(*drawn, "gusty", 0, settings)
    assert (o.complete, o.uavs_lost) == (True, 0)
    mission = flown[-1]
    assert mission.coord.model.waypoints == {"uav1_waypoint_2"}
    executed = mission.fleet.executed_for_check()
    assert "uav1_waypoint_2" in [s.point for s in executed.uavs["uav1"]]
    res = simulate(mission.fleet.instance, executed)
    assert res.feasible, res.violations


# from the waypoint: land at g0, then g1 (a ground point is served by a landing)
LANDING_ELSEWHERE = plan_doc({"uav0": [{"recharge": "g0", "ugv": "ugv0"}, {"recharge": "g1", "ugv": "ugv0"}]},
                             {"ugv0": [{"recharge": "g0", "uav": "uav0"}, {"recharge": "g1", "uav": "uav0"}]})
A0_TO_G1 = (2000.0 / A0_TO_G1_M, -3000.0 / A0_TO_G1_M)  # the unit vector of uav0's way home


def flying_home(factor: float):
    """(model, fleet, report) at 400 s: uav0 reached a0 at 300 s with 700 J and is 1000 m along its leg home
    to g1, which draws `factor` times the model."""
    inst = tiny_instance(params={"battery_reserve": 0.1})
    model = MissionModel(inst)
    model.accept(model.initial_job(), Plan.from_dict(OUT_AND_ON), 0.0, "hand")
    cur = model.current
    fleet = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    legs = {}

    def uav_leg(agent):
        legs[agent] = legs.get(agent, 0) + 1
        return (factor, 1.0) if legs[agent] == 2 else (1.0, 1.0)
    fleet.world.uav_leg = uav_leg
    fleet.advance(400.0)
    return model, fleet, {**fleet.state_report(), "revision": 1, "leg_starts": {"uav0": [0.0, 3000.0, 700.0]}}


def test_a_uav_on_its_last_leg_is_turned_to_a_nearer_ground_point_where_it_lands_with_more():
    # the leg home to g1 draws twice the model (0.2 J/m): at 400 s, 500 J left and 2605.6 m to g1, which it
    # would reach with -21.1 J. From where it will be at 460 s (1600 m along, 380 J left), g0 is 1890.0 m
    # off and g1 2005.6 m: landing at g0 leaves 191 J.
    model, fleet, report = flying_home(2.0)
    a = report["agents"]["uav0"]
    assert (a["step"], a["battery_j"]) == (1, pytest.approx(500.0))
    assert (a["x"], a["y"]) == (pytest.approx(1000.0 * A0_TO_G1[0]), pytest.approx(3000.0 + 1000.0 * A0_TO_G1[1]))
    horizon = 460.0
    job = model.prepare(horizon, report)
    (w,) = job.waypoints
    waypoint = job.instance.task(w)
    # (within the report's rounding of the velocity, to the mm/s)
    assert (waypoint.x, waypoint.y) == (pytest.approx(1600.0 * A0_TO_G1[0], abs=0.05),
                                        pytest.approx(3000.0 + 1600.0 * A0_TO_G1[1], abs=0.05))
    assert job.instance.state.uavs["uav0"].battery_j == pytest.approx(700.0 - 1600.0 * 0.2, abs=0.01)
    assert job.instance.state.visited == {"g0", w} and not job.instance.has_task("a0")  # a0 was visited: done
    assert any("its leg to g1 ends at waypoint" in n for n in job.notes)
    rev = model.accept(job, Plan.from_dict(LANDING_ELSEWHERE), 0.0, "hand")
    fleet.advance(horizon, before=True)
    assert fleet.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number) == []
    while not fleet.done():
        fleet.advance(fleet.next_event_time())
    assert fleet.violations == [] and not fleet.agents["uav0"].dead
    executed = fleet.executed_for_check()
    assert [s.point for s in executed.uavs["uav0"]] == ["a0", w, "g0", "g1"]
    res = simulate(fleet.instance, executed)
    assert res.feasible, res.violations
    home_m = math.hypot(1600.0 * A0_TO_G1[0], 3000.0 + 1600.0 * A0_TO_G1[1])
    assert res.timelines["uav0"][2].battery_j == pytest.approx(380.0 - home_m * 0.1, abs=0.05)  # 191 J at g0


def test_a_uav_on_its_last_leg_flies_on_when_no_ground_point_is_better():
    # the same leg at 1.2 times the model: at 400 s 580 J, g1 reached with 580 - 2605.6 x 0.12 = 267 J; no turn
    model, fleet, report = flying_home(1.2)
    assert model.prepare(460.0, report).waypoints == ()


TWO_SORTIES = plan_doc({"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}, {"visit": "a1"},
                                 {"recharge": "g1", "ugv": "ugv0"}]},
                       {"ugv0": [{"recharge": "g0", "uav": "uav0"}, {"recharge": "g1", "uav": "uav0"}]})


def test_a_step_the_fleet_reports_under_way_is_committed_though_the_plan_says_it_starts_later():
    # the world flies uav0 at 1.5 times the model: its second sortie (to a1) starts 200 s before the plan's
    # time. A replan 10 s after the fleet reports it flying there keeps that leg: by the plan's times it starts
    # after the horizon, and a revision that changed it is one the fleet refuses
    inst = tiny_instance(aerial=((0.0, 3000.0), (2000.0, 3000.0)), params={"battery_reserve": 0.1})
    model = MissionModel(inst)
    model.accept(model.initial_job(), Plan.from_dict(TWO_SORTIES), 0.0, "hand")
    cur = model.current
    planned = cur.timelines["uav0"][2].depart_s
    fleet = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    fleet.world.uav_leg = lambda agent: (1.0, 1.5)
    t = 0.0
    while fleet.agent_report("uav0")["step"] < 2 or fleet.agent_report("uav0")["mode"] != "flying":
        t += 10.0
        fleet.advance(t)
    assert t + 10.0 < planned - 100.0
    report = {**fleet.state_report(), "revision": 1}
    job = model.prepare(t + 10.0, report)
    assert job.counts["uav0"] == 3  # a0, the recharge at g0, and the leg to a1 under way
    rest = plan_doc({"uav0": [{"recharge": "g1", "ugv": "ugv0"}]}, {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
    rev = model.accept(job, Plan.from_dict(rest), 0.0, "hand")
    fleet.advance(t + 10.0, before=True)
    assert fleet.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number) == []
