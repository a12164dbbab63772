"""A windy world over DDS: the planner and the mock fleet as real processes, the fleet playing the
`windy` preset. With the planner's defaults (a battery reserve, the watch, replans from what the
fleet measured) the mission completes with no UAV lost and the executed mission, replayed with what
the world did, checks; the same world flown by a planner with no reserve and no watch loses a UAV
or lands inside the battery (the difference the defaults make)."""
import pytest

from ros_faults import Mission
from coroute_ros.planners.defaults import BATTERY_RESERVE
from coroute_ros.problem.generator import generate
from coroute_ros.problem.params import VehicleParams

pytest.importorskip("rclpy")

# greedy-construct: fast and deterministic; U15G5 seed 1 and world seed 1, picked with the in-process
# harness (coroute_ros/bench/disturbances.py) as a mission the defaults fly safely and no safety does not
FLEET = {"speedup": 300.0, "ack_timeout": 3.0, "hold_timeout": 40.0, "disturbance": "windy", "disturbance_seed": 1}


def fly(tmp_path, salt, planner):
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "instance.json"
    generate(15, 5, 2, 1, seed=1, params=VehicleParams(battery_reserve=0.1)).save(path)
    m = Mission(tmp_path, salt, {"method": "greedy-construct", "instance_file": str(path), **planner}, FLEET)
    try:
        m.start_fleet_first()
        m.wait(lambda: (m.status.get("revision") or 0) >= 1, 40.0, "the first plan")
        ex = m.executed(timeout=150.0)
        return m, ex, m.status
    finally:
        m.close()


def test_a_windy_world_with_the_planners_defaults_loses_no_uav_and_checks(tmp_path):
    m, ex, st = fly(tmp_path / "safe", 41, {})
    rules = [v["rule"] for v in ex["fleet_violations"]]
    assert "battery" not in rules, ex["fleet_violations"]  # no UAV ran empty
    assert ex["mission_complete"] and ex["unvisited"] == [], ex["verdict"]
    assert st["lost"] == [] and st["battery_reserve"] == BATTERY_RESERVE
    assert st["world_estimate"]["legs"] >= 4 and st["world_estimate"]["energy_factor"] > 1.0  # it learned the wind
    # the executed mission, replayed with what the world did: its battery rule is the fleet's
    r = m.check_executed()
    assert (r.returncode == 0) == ("battery_reserve" not in rules), r.stdout + r.stderr


def test_the_same_world_without_reserve_or_watch_loses_a_uav_or_breaks_the_battery_rule(tmp_path):
    _, ex, st = fly(tmp_path / "unsafe", 43, {"battery_reserve": 0.0, "watch": False, "learn_world": False,
                                             "energy_margin": 0.0})
    rules = {v["rule"] for v in ex["fleet_violations"]}
    assert rules & {"battery", "battery_reserve"}, ex["fleet_violations"]
    assert "battery" not in rules or st["lost"], st  # a UAV that ran empty is lost at once
