"""Every refusal of docs/PROBLEM.md section 3 (and of plan files) names the field, as our own error type."""
import copy
import json

import pytest

from builders import tiny_doc
from coroute_ros.problem.errors import InstanceError, PlanError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import Instance
from coroute_ros.simulation.plan import Plan


def refuse(mutate, field_part):
    doc = tiny_doc()
    mutate(doc)
    with pytest.raises(InstanceError) as e:
        Instance.from_dict(doc)
    assert field_part in e.value.field, (e.value.field, str(e.value))
    assert "\n" not in str(e.value)
    return e.value


def test_round_trip_through_json(tmp_path):
    inst = generate(15, 5, 2, 2, "gaussian", seed=3)
    path = tmp_path / "i.json"
    inst.save(path)
    again = Instance.load(path)
    assert again.to_dict() == inst.to_dict()
    assert json.loads(path.read_text())["schema"] == "coroute.instance/1"


@pytest.mark.parametrize("mutate,field", [
    (lambda d: d.update(schema="coroute.instance/2"), "schema"),
    (lambda d: d["tasks"][2].pop("id"), "tasks[2].id"),
    (lambda d: d["tasks"][2].update(id="g0"), "tasks[2].id"),
    (lambda d: d["tasks"][1].update(road_node=7), "tasks[1].road_node"),
    (lambda d: d["tasks"][1].update(road_node=-1), "tasks[1].road_node"),
    (lambda d: d["tasks"][2].update(x=1e6), "tasks[2]"),
    (lambda d: d["tasks"][2].update(x=float("nan")), "tasks[2].x"),
    (lambda d: d["tasks"][2].update(y=float("inf")), "tasks[2].y"),
    (lambda d: d["tasks"][2].update(kind="underwater"), "tasks[2].kind"),
    (lambda d: d["params"].update(uav_speed=-1.0), "params.uav_speed"),
    (lambda d: d["params"].update(recharge_s=float("nan")), "params.recharge_s"),
    (lambda d: d["params"].update(warp=1.0), "params.warp"),
    (lambda d: d["team"].update(uavs=[]), "team.uavs"),
    (lambda d: d["team"].update(ugvs=[]), "team.ugvs"),
    (lambda d: d["team"].update(ugvs=["uav0"]), "team.ugvs[0]"),
    (lambda d: d.update(depot="a0"), "depot"),
    (lambda d: d.update(depot="nowhere"), "depot"),
    (lambda d: d.pop("tasks"), "tasks"),
    (lambda d: d["roads"]["edges"].append([0, 9]), "roads.edges[2]"),
    (lambda d: d["roads"]["nodes"].append([5.0, 5.0]) or d["tasks"].append(
        {"id": "g9", "kind": "ground", "road_node": 3}), "tasks[3].road_node"),
    (lambda d: d.update(state={"time_s": -5.0}), "state.time_s"),
    (lambda d: d.update(state={"time_s": 5.0, "visited": ["zz"]}), "state.visited[0]"),
    (lambda d: d.update(state={"time_s": 5.0, "uavs": {"uav7": {}}}), "state.uavs.uav7"),
    (lambda d: d.update(state={"time_s": 5.0, "uavs": {"uav0": {"at": "a0", "ready_s": 5.0, "battery_j": 2e3}}}),
     "state.uavs.uav0.battery_j"),
    (lambda d: d.update(state={"time_s": 5.0, "uavs": {"uav0": {"at": "a0", "ready_s": 5.0, "battery_j": 10.0}}}),
     "state.uavs.uav0.battery_j"),
    (lambda d: d.update(state={"time_s": 5.0, "ugvs": {"ugv0": {"at_node": 99, "ready_s": 5.0}}}),
     "state.ugvs.ugv0.at_node"),
])
def test_bad_instance_is_refused_naming_the_field(mutate, field):
    refuse(mutate, field)


def test_unreadable_files(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InstanceError, match="not valid JSON"):
        Instance.load(bad)
    with pytest.raises(InstanceError, match="cannot read"):
        Instance.load(tmp_path / "missing.json")
    with pytest.raises(InstanceError, match="instance: must be an object"):
        Instance.from_dict([1, 2])


@pytest.mark.parametrize("doc,field", [
    ({"schema": "x"}, "schema"),
    ({"schema": "coroute.plan/1", "uavs": []}, "uavs"),
    ({"schema": "coroute.plan/1", "uavs": {"uav0": {}}}, "uavs.uav0"),
    ({"schema": "coroute.plan/1", "uavs": {"uav0": [5]}}, "uavs.uav0[0]"),
    ({"schema": "coroute.plan/1", "uavs": {"uav0": [{"hover": "a0"}]}}, "uavs.uav0[0]"),
    ({"schema": "coroute.plan/1", "uavs": {"uav0": [{"recharge": "g0"}]}}, "uavs.uav0[0].ugv"),
    ({"schema": "coroute.plan/1", "ugvs": {"ugv0": [{"visit": "g0"}]}}, "ugvs.ugv0[0]"),
    ({"schema": "coroute.plan/1", "mission_time_s": "soon"}, "mission_time_s"),
])
def test_bad_plan_is_refused_naming_the_field(doc, field):
    with pytest.raises(PlanError) as e:
        Plan.from_dict(copy.deepcopy(doc))
    assert e.value.field == field


def test_plan_round_trip(tmp_path):
    doc = {"schema": "coroute.plan/1", "instance": "tiny", "planner": {"method": "x"}, "mission_time_s": 1.0,
           "uavs": {"uav0": [{"visit": "a0"}, {"recharge": "g0", "ugv": "ugv0"}]},
           "ugvs": {"ugv0": [{"recharge": "g0", "uav": "uav0"}]}}
    Plan.from_dict(doc).save(tmp_path / "p.json")
    assert json.loads((tmp_path / "p.json").read_text()) == doc
