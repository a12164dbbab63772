"""Driving the planner with standard ROS tools (docs/ROS.md): one result per command, the team as
parameters, RViz clicks and pose arrays, namespaces that keep two missions apart, --ros-args and
--help on the command line."""
import json
import subprocess
import time

import pytest

from ros_faults import PY, ROOT, Mission, aerial_visits

rclpy = pytest.importorskip("rclpy")

SCENARIO = {"method": "greedy-construct", "scenario": "U15G5-uniform-s1", "uavs": 2, "ugvs": 1}


def _set(client, node_name, params, timeout=10.0):
    from rclpy.parameter_client import AsyncParameterClient

    pc = AsyncParameterClient(client, node_name)
    assert pc.wait_for_services(timeout)
    fut = pc.set_parameters(params)
    end = time.monotonic() + timeout
    while not fut.done() and time.monotonic() < end:
        rclpy.spin_once(client, timeout_sec=0.05)
    return fut.result().results


def test_every_command_gets_one_result_and_a_folded_one_once_planned():
    from std_msgs.msg import String

    from coroute_ros.ros import interfaces
    from ros_in_process import planner_in_process

    with planner_in_process(31, SCENARIO, "coroute_test_results", follow=(interfaces.STATUS,
                                                                          interfaces.SYNC)) as (node, client):
        events = client.create_publisher(String, interfaces.EVENTS, interfaces.RELIABLE)
        assert client.wait_for(lambda: (client.status or {}).get("revision") == 1 and client.wait_planner(0.0)
                               and events.get_subscription_count() > 0, 30.0)
        task = {"id": "n0", "kind": "aerial", "x": 7200.0, "y": 9400.0}
        first = client.send("tasks", json.dumps({"op": "add", "tasks": [task], "request_id": "req-1"}), 10.0)
        assert first["accepted"] and first["detail"]["status"] == "queued" and first["detail"]["request_id"] == "req-1"
        assert first["detail"]["topic"] == "tasks" and first["detail"]["queued"] == 1
        again = client.send("tasks", json.dumps({"op": "add", "tasks": [task], "request_id": "req-2"}), 10.0)
        assert again["accepted"] and again["detail"]["status"] == "unchanged"
        bad = client.send("team", json.dumps({"op": "set", "uavs": ["uav__1"], "ugvs": ["ugv0"],
                                              "request_id": "req-3"}), 10.0)
        assert bad["accepted"] is False and bad["detail"]["status"] == "refused"
        assert bad["detail"]["field"] == "uavs[0]" and "name token" in bad["detail"]["reason"]
        raw = client.send("tasks", "{not json", 10.0)  # no request id to echo: the planner assigns one
        assert raw["accepted"] is False and raw["detail"]["request_id"] and raw["detail"]["field"] == "message"
        # a recharge event folds n0 in: its request gets a second result, with the revision
        cur = node.model.current
        k = next(i for i, s in enumerate(cur.plan.uavs["uav0"]) if s.action == "recharge")
        t = cur.timelines["uav0"][k]
        events.publish(String(data=json.dumps({"run": "f1", "seq": 1, "type": "recharge_start", "t": t.start_s,
                                               "agent": "uav0", "ugv": "ugv0", "point": t.point, "end_s": t.end_s})))
        assert client.wait_for(lambda: client.result_for("req-1", ("folded",)) is not None, 20.0)
        assert client.result_for("req-1", ("folded",))["revision"] == 2
        assert client.result_for("req-2", ("folded",)) is None  # it changed nothing


def test_the_team_as_parameters_and_rviz_input():
    from geometry_msgs.msg import Point, Pose, PoseArray, PointStamped
    from rclpy.parameter import Parameter

    from coroute_ros.ros import interfaces
    from ros_in_process import planner_in_process

    with planner_in_process(37, SCENARIO, "coroute_test_params", follow=(interfaces.STATUS,)) as (node, client):
        assert client.wait_for(lambda: (client.status or {}).get("revision") == 1 and client.wait_planner(0.0), 30.0)
        # reading returns the team in force
        assert node.get_parameter("team.uavs").value == ["uav0", "uav1"]
        assert node.get_parameter("team.ugvs").value == ["ugv0"]
        # an invalid team is refused at once, with the reason
        (res,) = _set(client, "coroute_planner", [Parameter("team.ugvs", Parameter.Type.STRING_ARRAY, ["uav1"])])
        assert not res.successful and res.reason.startswith("ugvs[0]:") and "named twice" in res.reason, res.reason
        (res,) = _set(client, "coroute_planner", [Parameter("team.ugvs", Parameter.Type.STRING_ARRAY, [])])
        assert not res.successful and "no UGV" in res.reason, res.reason
        assert client.wait_for(lambda: client.results and client.results[-1]["topic"] == "parameters", 5.0)
        assert client.results[-1]["status"] == "refused"
        # a valid one is queued, the same change as a team set message
        (res,) = _set(client, "coroute_planner", [Parameter("team.uavs", Parameter.Type.STRING_ARRAY, ["uav0"])])
        assert res.successful, res.reason
        assert client.wait_for(lambda: client.status["pending_changes"] == 1, 5.0)
        assert node.model.projected_team() == (["uav0"], ["ugv0"])
        assert client.wait_for(lambda: node.get_parameter("team.uavs").value == ["uav0", "uav1"], 5.0), \
            "not the team in force"
        # RViz: a click in the planner's frame is an aerial task; another frame is refused
        clicks = client.create_publisher(PointStamped, interfaces.CLICKED_POINT, interfaces.RELIABLE)
        poses = client.create_publisher(PoseArray, interfaces.TASK_POSES, interfaces.RELIABLE)
        assert client.wait_for(lambda: clicks.get_subscription_count() > 0 and poses.get_subscription_count() > 0, 10.0)
        seen = len(client.results)
        msg = PointStamped(point=Point(x=7200.0, y=9400.0))
        msg.header.frame_id = "map"
        clicks.publish(msg)
        assert client.wait_for(lambda: len(client.results) > seen, 5.0)
        r = client.results[-1]
        assert r["topic"] == "clicked_point" and r["status"] == "queued" and r["queued"] == 1
        msg.header.frame_id = "odom"
        clicks.publish(msg)
        assert client.wait_for(lambda: len(client.results) > seen + 1, 5.0)
        r = client.results[-1]
        assert r["status"] == "refused" and r["field"] == "header.frame_id" and "'map'" in r["reason"]
        arr = PoseArray(poses=[Pose(), Pose()])
        arr.header.frame_id = "map"
        arr.poses[0].position.x, arr.poses[0].position.y = 6000.0, 8000.0
        arr.poses[1].position.x, arr.poses[1].position.y = 6500.0, 8200.0
        poses.publish(arr)
        assert client.wait_for(lambda: len(client.results) > seen + 2, 5.0)
        r = client.results[-1]
        assert r["topic"] == "tasks/poses" and r["status"] == "queued" and r["queued"] == 2
        assert client.wait_for(lambda: client.status["pending_changes"] == 3, 5.0)


def test_two_missions_in_two_namespaces_on_one_domain(tmp_path):
    """`-r __ns:=/team_a` and `/team_b` on both nodes of each mission: both complete, and nothing of
    one reaches the other (each planner's tasks, team and plan are its own)."""
    fleet = {"speedup": 3000.0, "rate_hz": 20.0, "ack_timeout": 3.0}
    a = Mission(tmp_path / "a", 41, {"method": "greedy-construct", "scenario": "U12G4-uniform-s1", "uavs": 1,
                                     "ugvs": 1}, fleet, namespace="/team_a")
    b = Mission(tmp_path / "b", 41, {"method": "greedy-construct", "scenario": "U16G5-uniform-s2", "uavs": 2,
                                     "ugvs": 1}, fleet, namespace="/team_b")
    try:
        for m in (a, b):
            m.start("planner")
        for m in (a, b):
            m.wait(lambda: m.status.get("revision") == 1, 40.0, "the first plan")
            m.start("fleet")
        a.add_task({"id": "only_a", "kind": "aerial", "x": 7200.0, "y": 9400.0})
        ex_a, ex_b = a.executed(), b.executed()
    finally:
        a.close()
        b.close()
    assert ex_a["mission_complete"] and ex_b["mission_complete"]
    assert len(ex_a["instance"]["tasks"]) == 12 + 4 + 1 and len(ex_b["instance"]["tasks"]) == 16 + 5
    assert "only_a" in aerial_visits(ex_a) and "only_a" not in {t["id"] for t in ex_b["instance"]["tasks"]}
    assert a.status["team"] == {"uavs": ["uav0"], "ugvs": ["ugv0"]}
    assert b.status["team"] == {"uavs": ["uav0", "uav1"], "ugvs": ["ugv0"]}
    for m in (a, b):
        r = m.check_executed()
        assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("argv", [
    ["-m", "coroute_ros.cli.main", "planner", "--help"],
    ["-m", "coroute_ros.cli.main", "fleet", "--help"],
    ["-m", "coroute_ros.ros.planner_node", "--help"],
    ["-m", "coroute_ros.ros.mock_fleet_node", "--help"],
])
def test_help_prints_help_and_starts_nothing(argv):
    t0 = time.monotonic()
    r = subprocess.run([PY] + argv, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "usage" in r.stdout.lower() and "--ros-args" in r.stdout, r.stdout + r.stderr
    assert time.monotonic() - t0 < 30.0


def test_ros_args_only_on_the_node_commands():
    r = subprocess.run([PY, "-m", "coroute_ros.cli.main", "status", "--ros-args", "-p", "x:=1"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--ros-args" in r.stderr and "Traceback" not in r.stderr
    from coroute_ros.cli import _ros

    assert _ros.ros_args({"speedup": 2.0}, None, ["--ros-args", "-p", "speedup:=9.0", "-r", "__ns:=/team_a"]) == \
        ["--ros-args", "-p", "speedup:=2.0", "-p", "speedup:=9.0", "-r", "__ns:=/team_a"]
