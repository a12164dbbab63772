"""End to end over real DDS on localhost: the mock fleet and the planner as separate processes, this
test as a third node. One mission is played (module fixture, bounded in time): bad messages first,
then a task added, a UAV removed, a UGV and a UAV added mid-mission; the tests check what came of it."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from coroute_ros.ros.processes import stop_processes

rclpy = pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = 1 + (os.getpid() * 7 + 13) % 100
SPEEDUP = 1500.0
# until this test has caught the first plan: its first recharge (about 30 min in) is then 90 s away, so the
# replan it brings cannot replace revision 1 before a late-joining test node sees it
START_SPEEDUP = 20.0
SCENARIO = "U15G5-uniform-s1"


def _bad_messages(far_xy):
    nan_task = '{"op": "add", "tasks": [{"id": "bad1", "kind": "aerial", "x": NaN, "y": 8000}]}'
    inf_task = '{"op": "add", "tasks": [{"id": "bad2", "kind": "aerial", "x": 5000, "y": -Infinity}]}'
    return [
        ("tasks", nan_task, "finite"),
        ("tasks", inf_task, "finite"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "bad3", "kind": "drone", "x": 1, "y": 1}]}), "kind"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "bad4", "kind": "ground", "road_node": 999}]}),
         "off the road"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "bad5", "kind": "ground", "x": 123.0, "y": 456.0}]}),
         "off the road"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "bad6", "kind": "aerial", "x": far_xy[0],
                                                      "y": far_xy[1]}]}),
         "reach"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "a0", "kind": "aerial", "x": 1.0, "y": 2.0}]}),
         "other coordinates"),
        ("team", json.dumps({"op": "set", "uavs": [], "ugvs": ["ugv0"]}), "no UAV"),
        ("team", json.dumps({"op": "set", "uavs": ["uav0"], "ugvs": []}), "no UGV"),
        ("team", json.dumps({"op": "remove", "ugvs": ["ugv0"]}), "no UGV"),
        ("tasks", '{"op": "add", "tasks": [{"id": ', "malformed JSON"),
        ("team", "uav0,uav1", "malformed JSON"),
    ]


def _completed(p: subprocess.Popen, timeout: float) -> subprocess.CompletedProcess:
    """What subprocess.run gives, for a process already started."""
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        raise
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def _tails(out: Path, lines: int = 15) -> str:
    """The last lines of each node's log, for a failure message that says what the nodes did."""
    return "".join(f"\n--- {log.name}\n" + "\n".join(log.read_text().splitlines()[-lines:])
                   for log in sorted(out.glob("*.log")))


@pytest.fixture(scope="module")
def mission(tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED="1")
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))
    logs = {k: open(out / f"{k}.log", "w") for k in ("fleet", "planner")}
    py = sys.executable
    procs = [
        subprocess.Popen([py, "-m", "coroute_ros.ros.mock_fleet_node", "--ros-args",
                          "-p", f"speedup:={START_SPEEDUP}", "-p", f"out_dir:={out}", "-p", "exit_on_complete:=true",
                          "-p", "ack_timeout:=20.0"],
                         cwd=ROOT, env=env, stdout=logs["fleet"], stderr=subprocess.STDOUT),
        subprocess.Popen([py, "-m", "coroute_ros.ros.planner_node", "--ros-args", "--params-file",
                          str(ROOT / "config" / "planner.yaml"), "-p", "method:=greedy-construct",
                          "-p", f"scenario:={SCENARIO}"],
                         cwd=ROOT, env=env, stdout=logs["planner"], stderr=subprocess.STDOUT),
    ]
    from nav_msgs.msg import Path as PathMsg

    from coroute_ros.ros import interfaces
    from coroute_ros.ros.client import Client

    rclpy.init(args=[])
    node = Client("coroute_test", follow=(interfaces.STATUS, interfaces.PLAN, interfaces.EXECUTED,
                                          interfaces.FLEET_STATE))
    paths = {}
    for agent in ("uav0", "uav1", "ugv0"):
        node.create_subscription(PathMsg, interfaces.path_topic(agent), lambda m, a=agent: paths.setdefault(a, m),
                                 interfaces.LATCHED)
    res = {"out": out, "refusals": [], "paths": paths}
    try:
        assert node.wait_for(lambda: interfaces.PLAN in node.last and (node.status or {}).get("revision") == 1
                             and node.wait_planner(0.0), 40.0), f"no plan from the planner: {_tails(out)}"
        assert node.wait_for(lambda: len(paths) == 3, 10.0), f"paths missing: {_tails(out)}"
        first = node.last[interfaces.PLAN]
        res["first_plan"] = first
        t1 = first["mission_time_s"]
        # parameters: descriptors with ranges, read-only where a live change makes no sense
        from rclpy.parameter import Parameter
        from rclpy.parameter_client import AsyncParameterClient

        pc = AsyncParameterClient(node, "coroute_planner")
        fleet_params = AsyncParameterClient(node, "coroute_mock_fleet")
        assert pc.wait_for_services(10.0)
        outcomes = []
        for name, value in (("samples", 256), ("samples", 0), ("method", "nope"), ("frame_id", "odom"),
                            ("replan_time_budget", 1.5), ("method", "greedy-construct")):
            fut = pc.set_parameters([Parameter(name, value=value)])
            rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
            outcomes.append((name, value, fut.result().results[0].successful))
        res["params"] = outcomes
        # bad messages: each refused with a reason, nothing else changes
        for topic, text, reason in _bad_messages((90000.0, 90000.0)):
            before = dict(node.status)
            v = node.send(topic, text, 10.0)
            after = node.status
            res["refusals"].append((text, reason, v["accepted"], v["detail"],
                                    {k: (before.get(k), after.get(k)) for k in
                                     ("revision", "pending_changes", "tasks", "team")}))
        assert fleet_params.wait_for_services(10.0)
        fut = fleet_params.set_parameters([Parameter("speedup", value=SPEEDUP)])
        rclpy.spin_until_future_complete(node, fut, timeout_sec=10.0)
        assert fut.result().results[0].successful
        # changes mid-mission
        script = [(0.15, "tasks", json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial",
                                                                      "x": 7200.0, "y": 9400.0}]})),
                  (0.15, "team", json.dumps({"op": "remove", "uavs": ["uav1"]})),
                  (0.40, "team", json.dumps({"op": "add", "uavs": ["uav2"], "ugvs": ["ugv1"]}))]
        sent_rev = 1
        verdicts = []
        sped_up = None
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and interfaces.EXECUTED not in node.last:
            node.spin_for(0.05)
            t = node.last.get(interfaces.FLEET_STATE, {}).get("t", 0.0)
            rev = node.last[interfaces.PLAN]["revision"]
            if not script and rev >= sent_rev and sped_up is None and fleet_params.wait_for_services(5.0):
                # every change folded in: the rest of the mission at twice the speed (live, as `ros2 param set`)
                sped_up = fleet_params.set_parameters([Parameter("speedup", value=2 * SPEEDUP)])
            while script and t >= script[0][0] * t1 and rev >= sent_rev:
                frac, topic, text = script.pop(0)
                verdicts.append((frac, t, node.send(topic, text, 10.0)["accepted"]))
                if not script or script[0][0] != frac:
                    sent_rev = rev + 1
        node.spin_for(0.5)
        # the command line, against the same (still running) planner: three commands at once (the two
        # changes are refused, so none of them changes what another one sees)
        cli = [sys.executable, "-m", "coroute_ros.cli.main"]
        # each ends by its own deadline (cli/_watchdog.py); a stack dump says where if that is what ended it
        cli_env = dict(env, PYTHONFAULTHANDLER="1")
        runs = [subprocess.Popen(cli + args + ["--domain-id", str(DOMAIN), "--timeout", "15"], cwd=ROOT, env=cli_env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                for args in (["status", "--json"], ["tasks", "add", "--aerial", "far", "90000", "90000"],
                             ["team", "set", "--uavs", "uav0", "--ugvs", ""])]
        res["cli"] = [_completed(p, 60) for p in runs]
        res.update(verdicts=verdicts, executed=node.last.get(interfaces.EXECUTED), status=node.status,
                   plans=node.received.get(interfaces.PLAN, []))
    finally:
        node.destroy_node()
        rclpy.shutdown()
        stop_processes(procs, logs.values())
    return res


def test_every_agent_gets_a_latched_path(mission):
    first = mission["first_plan"]
    for agent, path in mission["paths"].items():
        assert path.header.frame_id == "map"
        assert len(path.poses) >= 2
        stamps = [p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in path.poses]
        assert stamps == sorted(stamps)
        steps = first["plan"]["uavs" if agent.startswith("uav") else "ugvs"][agent]
        recharges = sum(1 for s in steps if "recharge" in s)
        if agent.startswith("uav"):
            ground = [p for p in path.poses[1:] if p.pose.position.z == 0.0]
            assert len(ground) == 2 * recharges  # landing and take-off of each recharge stop
        # last pose: end of the last recharge, as planned
        assert abs(stamps[-1] - steps[-1]["end_s"]) < 1e-3


def test_bad_messages_are_refused_with_a_reason_and_change_nothing(mission):
    assert len(mission["refusals"]) == 12
    for text, reason, accepted, detail, pairs in mission["refusals"]:
        assert accepted is False, text
        assert reason in detail["reason"] or reason in detail["field"], (text, detail)
        for key, (before, after) in pairs.items():
            assert before == after, (text, key, before, after)


def test_changes_are_folded_in_and_everything_visited(mission):
    ex = mission["executed"]
    assert ex is not None, f"the mission did not finish; logs in {mission['out']}"
    assert all(v[2] for v in mission["verdicts"]) and len(mission["verdicts"]) == 3
    assert ex["unvisited"] == []
    assert ex["fleet_violations"] == []
    assert ex["check_feasible"], ex["check_violations"]
    plan = ex["plan"]
    visits = {s["visit"] for steps in plan["uavs"].values() for s in steps if "visit" in s}
    assert "n0" in visits
    revs = {p["revision"]: p for p in mission["plans"]}
    assert max(revs) >= 3
    removed_at = next(p for p in revs.values() if "uav1" not in p["active_team"]["uavs"])
    assert len(plan["uavs"]["uav1"]) == removed_at["committed"]["uav1"]  # nothing after it left
    assert plan["uavs"]["uav1"][-1].get("recharge")
    assert plan["ugvs"]["ugv1"], "the added UGV is used"
    st = mission["status"]
    assert st["replans"] >= 2 and st["last_replan_latency_s"] is not None and st["method_in_use"] == "greedy-construct"


def test_executed_mission_passes_coroute_check(mission):
    out = mission["out"]
    r = subprocess.run([sys.executable, "-m", "coroute_ros.cli.main", "check", str(out / "executed_instance.json"),
                        str(out / "executed_plan.json")], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "feasible" in r.stdout


def test_command_line_talks_to_the_planner(mission):
    status, far, team = mission["cli"]
    assert status.returncode == 0, status.stderr
    assert json.loads(status.stdout.splitlines()[-1])["mission_complete"] is True
    assert far.returncode == 2 and "refused" in far.stdout and "reach" in far.stdout, far.stdout + far.stderr
    assert team.returncode == 2 and "no UGV" in team.stdout, team.stdout + team.stderr


def test_parameters_have_ranges_and_read_only_ones(mission):
    assert mission["params"] == [("samples", 256, True), ("samples", 0, False), ("method", "nope", False),
                                 ("frame_id", "odom", False), ("replan_time_budget", 1.5, True),
                                 ("method", "greedy-construct", True)]
