"""Defaults live in one place (planners/defaults.py, problem/params.py): the node's YAML and the
CLI agree with them."""
from pathlib import Path

import yaml

from coroute_ros.cli.main import build_parser
from coroute_ros.planners import defaults
from coroute_ros.problem.params import VehicleParams

ROOT = Path(__file__).resolve().parents[2]


def test_planner_yaml_matches_the_defaults():
    doc = yaml.safe_load((ROOT / "config" / "planner.yaml").read_text())["coroute_planner"]["ros__parameters"]
    expected = defaults.node_defaults()
    shared = set(doc) & set(expected)
    assert {"method", "samples", "replan_time_budget", *VehicleParams.ALL_FIELDS} <= shared
    for key in shared:
        assert doc[key] == expected[key], key


def test_the_planner_node_declares_the_defaults():
    from coroute_ros.ros.planner_node import PARAMS

    for key, value in defaults.node_defaults().items():
        assert PARAMS[key][0] == value, key


def test_demo_cli_reads_the_defaults():
    args = build_parser().parse_args(["demo"])
    assert (args.method, args.samples, args.budget) == (defaults.DEFAULT_METHOD, defaults.SAMPLES,
                                                        defaults.REPLAN_TIME_BUDGET_S)


def test_vehicle_defaults_are_the_papers():
    d = defaults.vehicle_defaults()
    assert d == {"uav_speed": 10.0, "ugv_speed": 4.5, "uav_battery_j": 287700.0, "uav_power_w": 198.599,
                 "recharge_s": 900.0, "recharge_model": "fixed", "recharge_min_s": 0.0}
