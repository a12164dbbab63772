"""Over real DDS: an agent that goes silent is marked lost and its tasks reassigned; the planner is
SIGKILLed and resumes the mission from its state file; the mission still completes and checks."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from coroute_ros.ros.processes import stop_processes

rclpy = pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = 1 + (os.getpid() * 7 + 61) % 100


def _planner(py, env, state, log):
    return subprocess.Popen([py, "-m", "coroute_ros.ros.planner_node", "--ros-args", "-p", "method:=greedy-construct",
                             "-p", "scenario:=U15G5-uniform-s1", "-p", f"state_file:={state}",
                             "-p", "lost_timeout:=1.0", "-p", "status_period:=0.2"],
                            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)


def test_lost_agent_and_resume_after_sigkill(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED="1")
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))
    state = tmp_path / "mission.json"
    py = sys.executable
    logs = [open(tmp_path / n, "w") for n in ("fleet.log", "planner1.log", "planner2.log")]
    fleet = subprocess.Popen([py, "-m", "coroute_ros.ros.mock_fleet_node", "--ros-args", "-p", "speedup:=1600.0",
                              "-p", "rate_hz:=20.0",
                              "-p", f"out_dir:={tmp_path}", "-p", "exit_on_complete:=true", "-p", "silent:=uav1",
                              "-p", "ack_timeout:=2.0"],
                             cwd=ROOT, env=env, stdout=logs[0], stderr=subprocess.STDOUT)
    procs = [fleet, _planner(py, env, state, logs[1])]
    from coroute_ros.ros import interfaces
    from coroute_ros.ros.client import Client

    rclpy.init(args=[])
    node = Client("coroute_test_resume", follow=(interfaces.STATUS, interfaces.PLAN, interfaces.EXECUTED,
                                                 interfaces.FLEET_STATE))
    try:
        assert node.wait_for(lambda: (node.status or {}).get("revision") or 0, 40.0)
        # uav1 publishes nothing: marked lost, removed at the next recharge event
        assert node.wait_for(lambda: "uav1" in node.status["lost"] and node.status["revision"] >= 2
                             and "uav1" not in node.status["team"]["uavs"], 30.0), node.status
        rev = node.status["revision"]
        assert state.exists()
        procs[1].send_signal(signal.SIGKILL)
        procs[1].wait(10)
        procs.append(_planner(py, env, state, logs[2]))
        # the new process resumes the same mission: same revision, uav1 still lost
        new_pid = procs[2].pid
        assert node.wait_for(lambda: (node.status or {}).get("pid") == new_pid, 40.0), node.status
        assert node.status["lost"] == ["uav1"] and node.status["revision"] == rev and node.status["latencies_s"]
        task = {"id": "n0", "kind": "aerial", "x": 7200.0, "y": 9400.0}
        for _ in range(10):  # the killed process may still look subscribed for a while; a repeated id is harmless
            v = node.send("tasks", json.dumps({"op": "add", "tasks": [task]}), 2.0)
            if v["accepted"] is not None:
                break
        assert v["accepted"], v
        # the rest of the mission at twice the speed (live, as `ros2 param set /coroute_mock_fleet speedup`)
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient
        fleet_params = AsyncParameterClient(node, "coroute_mock_fleet")
        if fleet_params.wait_for_services(5.0):
            rclpy.spin_until_future_complete(node, fleet_params.set_parameters([Parameter("speedup", value=3200.0)]),
                                             timeout_sec=5.0)
        assert node.wait_for(lambda: interfaces.EXECUTED in node.last, 60.0), "mission did not finish"
        node.spin_for(0.3)
        ex = node.last[interfaces.EXECUTED]
        assert ex["check_feasible"], ex["check_violations"]
        assert ex["unvisited"] == [] and ex["fleet_violations"] == []
        visits = {s["visit"]: u for u, steps in ex["plan"]["uavs"].items() for s in steps if "visit" in s}
        assert "n0" in visits and visits["n0"] != "uav1"
        assert ex["revision"] > rev
    finally:
        node.destroy_node()
        rclpy.shutdown()
        stop_processes(procs, logs)
    r = subprocess.run([py, "-m", "coroute_ros.cli.main", "check", str(tmp_path / "executed_instance.json"),
                        str(tmp_path / "executed_plan.json")], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
