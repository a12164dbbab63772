"""Over real DDS, one mission that goes wrong in every way a field mission can, bounded in time:
- raw strings fuzzed onto the task and team topics of the running planner: each one refused with a
  named field and reason, nothing accepted changes, the node lives on;
- a UGV that fails for good (the mock fleet's `dead`): marked lost, the UAVs bound for it released
  and replanned onto the other UGV at once (no recharge event needed);
- the mock fleet and then the planner SIGKILLed and restarted from their state files;
and still every task is visited, no aerial task twice, and the executed mission checks."""
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from coroute_ros.ros.processes import stop_processes

rclpy = pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = 1 + (os.getpid() * 7 + 89) % 100


def raw_strings(n=24, seed=6):
    """Malformed or hostile payloads for std_msgs/String on /coroute/tasks and /coroute/team."""
    rnd = random.Random(seed)
    good = json.dumps({"op": "add", "tasks": [{"id": "zz", "kind": "aerial", "x": 7200.0, "y": 9400.0}]})
    fixed = ["", " ", "null", "[]", "{}", "NaN", "1e999", "\x00", "[" * 5000 + "]" * 5000, good[:-3], good + "}",
             '{"op": "add", "tasks": [{"id": "zz", "kind": "aerial", "x": 1e400, "y": 0}]}',
             '{"op": "set", "uavs": ["uav0"], "ugvs": ["ugv0"], "extra": 1}', '{"op": "remove", "uavs": ["ghost"]}',
             '{"op": "add", "tasks": [{"id": "' + "x" * 100 + '", "kind": "aerial", "x": 1, "y": 1}]}',
             "\u202e\ufeff{\"op\": \"add\"}"]
    out = list(fixed)
    alphabet = '{}[]":,0123456789.-eE truefalsnul\\aopdkindtasksuavugv'
    while len(out) < n:
        out.append("".join(rnd.choice(alphabet) for _ in range(rnd.randint(1, 40))))
    return [("tasks" if i % 2 == 0 else "team", s) for i, s in enumerate(out)]


def _planner(py, env, state, log):
    return subprocess.Popen([py, "-m", "coroute_ros.ros.planner_node", "--ros-args", "-p", "method:=greedy-construct",
                             "-p", "scenario:=U20G6-uniform-s3", "-p", "uavs:=2", "-p", "ugvs:=2",
                             "-p", f"state_file:={state}", "-p", "lost_timeout:=1.0", "-p", "status_period:=0.2"],
                            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)


def _fleet(py, env, state, out, log):
    return subprocess.Popen([py, "-m", "coroute_ros.ros.mock_fleet_node", "--ros-args", "-p", "speedup:=3000.0",
                             "-p", "rate_hz:=20.0",
                             "-p", f"out_dir:={out}", "-p", "exit_on_complete:=true", "-p", "dead:=ugv1",
                             "-p", "ack_timeout:=3.0", "-p", f"state_file:={state}"],
                            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)


def test_hostile_input_dead_ugv_and_restarts(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED="1")
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))
    pstate, fstate = tmp_path / "mission.json", tmp_path / "fleet.json"
    py = sys.executable
    logs = [open(tmp_path / n, "w") for n in ("planner1.log", "fleet1.log", "fleet2.log", "planner2.log")]
    procs = [_planner(py, env, pstate, logs[0])]
    from coroute_ros.ros import interfaces
    from coroute_ros.ros.client import Client

    rclpy.init(args=[])
    node = Client("coroute_test_reliability", follow=(interfaces.STATUS, interfaces.PLAN, interfaces.EXECUTED,
                                                      interfaces.FLEET_STATE))
    try:
        assert node.wait_for(lambda: (node.status or {}).get("revision") == 1 and node.wait_planner(0.0), 40.0)
        # 1. hostile strings: every one refused and named, nothing accepted changes
        keys = ("revision", "tasks", "pending_changes", "team")
        before = {k: node.status[k] for k in keys}
        for topic, text in raw_strings():
            v = node.send(topic, text, 5.0)
            assert v["accepted"] is False, (topic, text[:60], v)
            assert v["detail"]["field"] and v["detail"]["reason"], v
            assert {k: v["status"][k] for k in keys} == before, text[:60]
        assert procs[0].poll() is None
        # 2. the fleet, with ugv1 dead from the start: the UAVs bound for it are released
        procs.append(_fleet(py, env, fstate, tmp_path, logs[1]))
        assert node.wait_for(lambda: "ugv1" in node.status["lost"] and node.status["revision"] >= 2
                             and node.status["team"]["ugvs"] == ["ugv0"], 40.0), node.status
        assert any("lost UGV" in n or "released" in n for st in node.received[interfaces.STATUS] for n in st["notes"])
        # 3. SIGKILL the fleet mid-mission, start it again from its state file
        assert node.wait_for(lambda: fstate.exists() and node.last[interfaces.FLEET_STATE]["revision"] >= 2, 20.0)
        t_kill = node.last[interfaces.FLEET_STATE]["t"]
        procs[1].send_signal(signal.SIGKILL)
        procs[1].wait(10)
        procs.append(_fleet(py, env, fstate, tmp_path, logs[2]))
        pid = procs[2].pid
        assert node.wait_for(lambda: node.last[interfaces.FLEET_STATE]["t"] > t_kill + 60.0
                             and interfaces.EXECUTED not in node.last, 30.0), "the fleet did not resume"
        # 4. SIGKILL the planner, start it again from its state file
        procs[0].send_signal(signal.SIGKILL)
        procs[0].wait(10)
        procs.append(_planner(py, env, pstate, logs[3]))
        pid = procs[3].pid
        assert node.wait_for(lambda: node.status.get("pid") == pid or interfaces.EXECUTED in node.last, 40.0)
        assert node.wait_for(lambda: interfaces.EXECUTED in node.last, 60.0), "mission did not finish"
        node.spin_for(0.3)
        ex = node.last[interfaces.EXECUTED]
    finally:
        node.destroy_node()
        rclpy.shutdown()
        stop_processes(procs, logs)
    assert ex["check_feasible"], ex["check_violations"]
    assert ex["unvisited"] == [] and ex["fleet_violations"] == [], ex["fleet_violations"]
    plan = ex["plan"]
    assert plan["ugvs"]["ugv1"] == []
    aerial = [s["visit"] for steps in plan["uavs"].values() for s in steps
              if "visit" in s and s["visit"].startswith("a")]
    assert len(aerial) == len(set(aerial)), "an aerial task was visited twice"
    r = subprocess.run([py, "-m", "coroute_ros.cli.main", "check", str(tmp_path / "executed_instance.json"),
                        str(tmp_path / "executed_plan.json")], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_last_ugv_lost_is_an_error_in_status_and_diagnostics():
    """In-process: a fleet state that stops listing the only UGV. The planner marks it lost, cannot
    remove it (no UGV would be left), keeps its plan and says so: status error, diagnostics ERROR."""
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String

    from coroute_ros.ros import interfaces
    from ros_in_process import planner_in_process

    params = {"method": "greedy-construct", "scenario": "U15G5-uniform-s1", "uavs": 2, "ugvs": 1,
              "lost_timeout": 0.5, "status_period": 0.1}
    with planner_in_process(97, params, "coroute_test_last_ugv") as (node, client):
        diags = []
        client.create_subscription(DiagnosticArray, interfaces.DIAGNOSTICS, lambda m: diags.append(m.status[0]), 10)
        state = client.create_publisher(String, interfaces.FLEET_STATE, interfaces.STREAM)
        assert client.wait_for(lambda: (client.status or {}).get("revision") == 1, 30.0)
        end = time.monotonic() + 20.0
        t = 0.0
        while time.monotonic() < end and not (client.status or {}).get("error"):
            t += 10.0
            agents = {"uav0": {"kind": "uav", "step": 0}, "uav1": {"kind": "uav", "step": 0}}
            if t < 30.0:
                agents["ugv0"] = {"kind": "ugv", "step": 0}
            state.publish(String(data=json.dumps({"t": t, "revision": 1, "agents": agents})))
            client.spin_for(0.1)
        st = client.status
        assert st["error"] and "no UGV left" in st["error"] and "best partial plan" in st["error"], st
        assert st["lost"] == ["ugv0"] and st["team"]["ugvs"] == ["ugv0"] and st["revision"] == 1
        assert client.wait_for(lambda: any(d.level == b"\x02" and "no UGV left" in d.message for d in diags), 5.0)


def test_a_change_queued_after_every_route_ended_is_still_planned():
    """In-process: the fleet has run every route of revision 1 (its state says stalled) and a task
    is queued, but no event will come to fold it in (found as a rare failure of the planner-restart
    fault test: every route ended while a replan ran, that replan was dropped because the fleet had
    not waited, and the mission sat with the task queued for ever). The planner replans on its own:
    revision 2 has the task, nothing stays queued."""
    from std_msgs.msg import String

    from coroute_ros.ros import interfaces
    from ros_in_process import planner_in_process

    params = {"method": "greedy-construct", "scenario": "U15G5-uniform-s1", "uavs": 2, "ugvs": 1,
              "lost_timeout": 0.0, "status_period": 0.1}
    with planner_in_process(98, params, "coroute_test_stalled", follow=(interfaces.STATUS, interfaces.PLAN)) as (node,
                                                                                                                 client):
        state = client.create_publisher(String, interfaces.FLEET_STATE, interfaces.STREAM)
        assert client.wait_for(lambda: (client.status or {}).get("revision") == 1, 30.0)
        t = float(client.status["predicted_mission_s"]) + 10.0
        agents = {"uav0": {"kind": "uav", "step": 0}, "uav1": {"kind": "uav", "step": 0},
                  "ugv0": {"kind": "ugv", "step": 0}}

        def fleet_states(seconds):  # the fleet, done with revision 1: its clock runs, nothing moves
            nonlocal t
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                t += 10.0
                state.publish(String(data=json.dumps({"t": t, "revision": 1, "stalled": True, "agents": agents})))
                client.spin_for(0.1)

        fleet_states(1.0)
        v = client.send("tasks", json.dumps({"op": "add", "tasks": [{"id": "late0", "kind": "aerial",
                                                                      "x": 7200.0, "y": 9400.0}]}), 5.0)
        assert v["accepted"], v
        end = time.monotonic() + 20.0
        while time.monotonic() < end and (client.status or {}).get("revision") != 2:
            fleet_states(0.2)
        st = client.status
        assert st["revision"] == 2 and st["pending_changes"] == 0 and st["tasks"] == 21, st
        assert client.wait_for(lambda: "late0" in json.dumps(client.last.get(interfaces.PLAN, {}).get("plan", {})), 5.0)
