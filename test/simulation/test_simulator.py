"""Hand-computed simulator cases (docs/PROBLEM.md section 5)."""
import math

import pytest

from builders import plan_doc, tiny_instance
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate


def run(inst, uavs, ugvs, claim=None):
    return simulate(inst, Plan.from_dict(plan_doc(uavs, ugvs, claim)))


def rules(result):
    return sorted({v.rule for v in result.violations})


def test_one_sortie_out_and_back():
    # 3 km out, 3 km back: 600 s of flight, 600 J; the UGV is already at the depot; recharge 100 s.
    inst = tiny_instance()
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}]},
            {"ugv0": [{"recharge": "g0", "uav": "uav0"}]}, claim=700.0)
    # g1 is never visited in this plan: only that rule breaks, times are still right
    assert rules(r) == ["unvisited"]
    assert r.mission_time_s == pytest.approx(700.0)
    land = r.timelines["uav0"][1]
    assert (land.arrive_s, land.start_s, land.end_s) == pytest.approx((600.0, 600.0, 700.0))
    assert land.battery_j == pytest.approx(400.0)


def full_tour(ugv_speed=5.0):
    """UAV: a0 (0, 3000) then lands at g1 (2000, 0); UGV drives 2 km to g1."""
    inst = tiny_instance(params={"ugv_speed": ugv_speed})
    return run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
               {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})


def test_ugv_waits_for_uav():
    r = full_tour(ugv_speed=5.0)  # UGV there at 400 s, UAV lands at 300 + 360.555 s
    assert r.feasible, r.violations
    land = 300.0 + math.hypot(2000, 3000) / 10.0
    ugv = r.timelines["ugv0"][0]
    assert ugv.arrive_s == pytest.approx(400.0)
    assert ugv.start_s == pytest.approx(land)
    assert r.mission_time_s == pytest.approx(land + 100.0)


def test_uav_waits_for_ugv():
    r = full_tour(ugv_speed=2.0)  # UGV needs 1000 s for 2 km
    assert r.feasible, r.violations
    uav = r.timelines["uav0"][1]
    assert uav.arrive_s == pytest.approx(300.0 + math.hypot(2000, 3000) / 10.0)
    assert uav.start_s == pytest.approx(1000.0)
    assert r.mission_time_s == pytest.approx(1100.0)


@pytest.mark.parametrize("order,expected", [(("uav1", "uav0"), 700.0), (("uav0", "uav1"), 800.0)])
def test_two_uavs_queue_on_one_ugv(order, expected):
    # uav0: a0 (0, 3000) and back lands at 600 s; uav1: a1 (0, -1000) and back lands at 200 s.
    inst = tiny_instance(aerial=((0.0, 3000.0), (0.0, -1000.0)), uavs=("uav0", "uav1"))
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}],
                   "uav1": [{"visit": "a1"}, {"visit": "g1"}, {"recharge": "g0", "ugv": "ugv0"}]},
            {"ugv0": [{"recharge": "g0", "uav": u} for u in order]})
    # uav1 detours over g1: 1000 + hypot(2000,1000) + 2000 m
    uav1_land = (1000 + math.hypot(2000, 1000) + 2000) / 10.0
    assert r.feasible, r.violations
    starts = {t.partner: t.start_s for t in r.timelines["ugv0"]}
    if order[0] == "uav1":
        assert starts["uav1"] == pytest.approx(uav1_land)
        assert starts["uav0"] == pytest.approx(max(600.0, uav1_land + 100.0))
        assert r.mission_time_s == pytest.approx(max(600.0, uav1_land + 100.0) + 100.0)
    else:
        assert starts == pytest.approx({"uav0": 600.0, "uav1": 700.0})
        assert r.mission_time_s == pytest.approx(expected)


EXACT_J = 0.1 * (3000.0 + math.hypot(2000.0, 3000.0))  # g0 -> a0 -> g1 at 0.1 J/m


@pytest.mark.parametrize("battery,feasible", [(EXACT_J, True), (EXACT_J - 1.0, False)])
def test_battery_exactly_at_the_limit_and_one_joule_over(battery, feasible):
    inst = tiny_instance(params={"uav_battery_j": battery})
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
            {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
    assert r.feasible is feasible
    if not feasible:
        bad = [v for v in r.violations if v.rule == "battery"]
        assert len(bad) == 1 and bad[0].agent == "uav0" and bad[0].step == 1
        assert "-1.0 J" in bad[0].message


def test_deadlock_is_reported():
    inst = tiny_instance(uavs=("uav0", "uav1"), ugvs=("ugv0", "ugv1"))
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}, {"visit": "g1"},
                            {"recharge": "g0", "ugv": "ugv1"}],
                   "uav1": [{"recharge": "g0", "ugv": "ugv1"}, {"recharge": "g0", "ugv": "ugv0"}]},
            {"ugv0": [{"recharge": "g0", "uav": "uav1"}, {"recharge": "g0", "uav": "uav0"}],
             "ugv1": [{"recharge": "g0", "uav": "uav0"}, {"recharge": "g0", "uav": "uav1"}]})
    assert not r.feasible
    assert rules(r) == ["deadlock"]
    assert {v.agent for v in r.violations} == {"uav0", "uav1", "ugv0", "ugv1"}


def test_uav_that_flew_and_never_recharged():
    inst = tiny_instance()
    r = run(inst, {"uav0": [{"visit": "a0"}, {"visit": "g1"}]}, {"ugv0": []})
    assert rules(r) == ["final_recharge"]


def test_unvisited_task_is_named():
    inst = tiny_instance(aerial=((0.0, 3000.0), (0.0, -1000.0)))
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
            {"ugv0": [{"recharge": "g1", "uav": "uav0"}]})
    assert rules(r) == ["unvisited"]
    assert "a1" in r.violations[0].message


def test_recharge_lists_must_match():
    inst = tiny_instance()
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
            {"ugv0": [{"recharge": "g0", "uav": "uav0"}]})
    assert rules(r) == ["recharge_mismatch"]
    r = run(inst, {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]}, {"ugv0": []})
    assert rules(r) == ["recharge_unmatched"]


def test_recharge_only_at_ground_points_and_known_ids():
    inst = tiny_instance()
    r = run(inst, {"uav0": [{"recharge": "a0", "ugv": "ugv0"}]}, {"ugv0": [{"recharge": "a0", "uav": "uav0"}]})
    assert rules(r) == ["recharge_point"]
    r = run(inst, {"uav0": [{"visit": "zz"}]}, {})
    assert rules(r) == ["unknown_task"]
    r = run(inst, {"uav9": []}, {})
    assert rules(r) == ["unknown_agent"]


def test_claimed_mission_time_must_match_to_a_tenth_of_a_second():
    inst = tiny_instance(params={"ugv_speed": 2.0})
    uavs = {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]}
    ugvs = {"ugv0": [{"recharge": "g1", "uav": "uav0"}]}
    assert run(inst, uavs, ugvs, claim=1100.05).feasible
    assert rules(run(inst, uavs, ugvs, claim=1100.2)) == ["mission_time"]


def test_plan_from_a_mid_mission_state():
    # uav0 hovers at a0 with 500 J at t=1000; the UGV is busy at the depot until 900 s.
    state = {"time_s": 1000.0, "visited": ["g0", "g1"],
             "uavs": {"uav0": {"at": "a0", "ready_s": 1000.0, "battery_j": 500.0}},
             "ugvs": {"ugv0": {"at_node": 0, "ready_s": 900.0}}}
    inst = tiny_instance(state=state)
    r = run(inst, {"uav0": [{"recharge": "g0", "ugv": "ugv0"}]}, {"ugv0": [{"recharge": "g0", "uav": "uav0"}]})
    assert r.feasible, r.violations
    assert r.timelines["uav0"][0].battery_j == pytest.approx(200.0)
    assert r.mission_time_s == pytest.approx(1400.0)
    # the same UAV doing nothing: it is in the air, so the plan is infeasible
    r = run(inst, {"uav0": []}, {"ugv0": []})
    assert rules(r) == ["final_recharge"]
