"""`coroute record` over real DDS on localhost: a short mission (planner and mock fleet as processes,
an agent added mid-mission), recorded by a third process stopped with SIGINT; the bag is read back
with rosbags."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coroute_ros.ros.processes import stop_processes

rclpy = pytest.importorskip("rclpy")
rosbags = pytest.importorskip("rosbags")
from coroute_ros.ros import interfaces  # noqa: E402  (needs rclpy)

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = int(os.environ.get("ROS_DOMAIN_ID") or 1 + (os.getpid() * 7 + 29) % 100)
SPEEDUP = 1000.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("bag")
    bag = out / "mission_bag"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED="1")
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))
    logs = {k: open(out / f"{k}.log", "w") for k in ("recorder", "fleet", "planner")}
    py = sys.executable
    recorder = subprocess.Popen([py, "-m", "coroute_ros", "record", "--out", str(bag), "--domain-id", str(DOMAIN)],
                                cwd=ROOT, env=env, stdout=logs["recorder"], stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 30.0  # subscribed before the mission starts: nothing volatile is missed
    while "recording" not in (out / "recorder.log").read_text() and time.monotonic() < deadline:
        assert recorder.poll() is None, (out / "recorder.log").read_text()
        time.sleep(0.1)
    procs = [
        subprocess.Popen([py, "-m", "coroute_ros.ros.mock_fleet_node", "--ros-args", "-p", f"speedup:={SPEEDUP}",
                          "-p", f"out_dir:={out}", "-p", "exit_on_complete:=true", "-p", "ack_timeout:=20.0"],
                         cwd=ROOT, env=env, stdout=logs["fleet"], stderr=subprocess.STDOUT),
        subprocess.Popen([py, "-m", "coroute_ros.ros.planner_node", "--ros-args", "-p", "method:=greedy-construct",
                          "-p", "scenario:=U15G5-uniform-s3"],
                         cwd=ROOT, env=env, stdout=logs["planner"], stderr=subprocess.STDOUT),
    ]
    from coroute_ros.ros.client import Client

    rclpy.init(args=[])
    node = Client("coroute_bag_test", follow=(interfaces.STATUS, interfaces.PLAN, interfaces.EXECUTED,
                                              interfaces.FLEET_STATE, interfaces.EVENTS))
    res = {"out": out, "bag": bag}
    try:
        assert node.wait_for(lambda: interfaces.PLAN in node.last and node.wait_planner(0.0), 40.0), "no plan"
        t1 = node.last[interfaces.PLAN]["mission_time_s"]
        added = False
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and interfaces.EXECUTED not in node.last:
            node.spin_for(0.05)
            if not added and node.last.get(interfaces.FLEET_STATE, {}).get("t", 0.0) >= 0.3 * t1:
                # agents that join mid-mission: their topics appear then and must be found
                change = json.dumps({"op": "add", "uavs": ["uav2"], "ugvs": ["ugv1"]})
                assert node.send("team", change, 10.0)["accepted"]
                added = True
        assert interfaces.EXECUTED in node.last, f"the mission did not finish; logs in {out}"
        node.spin_for(0.5)
        res["plans"] = node.received.get(interfaces.PLAN, [])
        res["events"] = node.received.get(interfaces.EVENTS, [])
    finally:
        node.destroy_node()
        rclpy.shutdown()
        t0 = time.monotonic()
        recorder.send_signal(signal.SIGINT)
        try:
            res["recorder_rc"] = recorder.wait(20.0)
        except subprocess.TimeoutExpired:
            recorder.kill()
            res["recorder_rc"] = None
        res["stop_s"] = time.monotonic() - t0
        stop_processes(procs, logs.values())
    res["recorder_log"] = (out / "recorder.log").read_text()
    return res


def _messages(bag):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t_ns, reader.deserialize(raw, conn.msgtype)))
    return types, qos, out


def test_sigint_leaves_a_complete_mcap_bag(recorded):
    assert recorded["recorder_rc"] == 0, recorded["recorder_log"]
    assert recorded["stop_s"] < 5.0
    bag = recorded["bag"]
    meta = (bag / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta and "version: 9" in meta
    mcap = bag / "mission_bag.mcap"
    head = mcap.read_bytes()[:40]
    assert head.startswith(b"\x89MCAP0\r\n") and b"ros2" in head  # the ros2 profile in the header
    assert mcap.read_bytes().endswith(b"\x89MCAP0\r\n")  # the footer magic: summary written


def test_topics_types_and_offered_qos(recorded):
    types, qos, msgs = _messages(recorded["bag"])
    agents = {"uav0": "uav", "uav1": "uav", "uav2": "uav", "ugv0": "ugv", "ugv1": "ugv"}
    want = {"/clock": "rosgraph_msgs/msg/Clock", "/coroute/status": "std_msgs/msg/String",
            "/coroute/plan": "std_msgs/msg/String", "/coroute/fleet/events": "std_msgs/msg/String",
            "/coroute/markers": "visualization_msgs/msg/MarkerArray"}
    for agent, kind in agents.items():
        want[f"/coroute/{agent}/path"] = "nav_msgs/msg/Path"
        want[f"/coroute/{agent}/odom"] = "nav_msgs/msg/Odometry"
        if kind == "uav":
            want[f"/coroute/{agent}/battery"] = "sensor_msgs/msg/BatteryState"
    extra = set(types) - set(want)
    assert extra <= {"/coroute/results"}, extra
    assert {t: types.get(t) for t in want} == want
    for topic in types:
        assert qos[topic], topic  # every topic carries the profiles its publishers offered
    for topic in ("/coroute/plan", "/coroute/uav2/path"):
        assert [(q.reliability.name, q.durability.name) for q in qos[topic]] == [("RELIABLE", "TRANSIENT_LOCAL")]
    for topic in ("/coroute/fleet/events", "/coroute/uav0/odom", "/clock"):
        assert all(q.durability.name == "VOLATILE" for q in qos[topic]), topic


def test_counts_match_the_mission(recorded):
    types, qos, msgs = _messages(recorded["bag"])
    # What DDS delivers before discovery has matched the recorder with a publisher is lost to every
    # subscriber alike (plan and paths are latched; volatile events are not), so compare from there on.
    revisions = [json.loads(m.data)["revision"] for _, m in msgs["/coroute/plan"]]
    heard = sorted({p["revision"] for p in recorded["plans"]})
    assert revisions == [r for r in heard if r >= revisions[0]] and len(revisions) >= 2  # the team change folded in
    events = [json.loads(m.data) for _, m in msgs["/coroute/fleet/events"]]
    seqs = sorted({e["seq"] for e in events})  # the fleet sends an event again until the planner acknowledges it
    assert seqs == list(range(seqs[0], seqs[-1] + 1))  # none lost once matched
    assert "mission_complete" in {e["type"] for e in events}
    assert {e["seq"] for e in recorded["events"] if e["seq"] >= seqs[0]} <= set(seqs)  # all another subscriber heard
    assert len(msgs["/coroute/uav2/path"]) >= 1 and len(msgs["/coroute/uav0/path"]) >= 2  # one per revision it is in
    import yaml
    meta = yaml.safe_load((recorded["bag"] / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]} == \
        {topic: len(m) for topic, m in msgs.items()}
    assert meta["message_count"] == sum(len(m) for m in msgs.values())
    clock = [m.clock.sec + m.clock.nanosec * 1e-9 for _, m in msgs["/clock"]]
    assert len(clock) > 50 and clock == sorted(clock)
    assert len(msgs["/coroute/uav2/odom"]) > 10
    for topic in msgs.values():
        ts = [t for t, _ in topic]
        assert ts == sorted(ts)


def _route(plan_msg, agent, kind):
    """The route the plan gives an agent: (x, y, planned time) of every step's point, in order."""
    from coroute_ros.problem.instance import Instance

    inst = Instance.from_dict(plan_msg["instance"])
    out = []
    for step in plan_msg["plan"]["uavs" if kind == "uav" else "ugvs"][agent]:
        t = inst.task(step.get("visit") or step.get("recharge"))
        if "recharge" in step:
            out.append((t.x, t.y, step["arrive_s"]))
        out.append((t.x, t.y, step["end_s"] if "recharge" in step else step["arrive_s"]))
    return out


def test_last_path_of_each_agent_is_the_last_plans_route(recorded):
    types, qos, msgs = _messages(recorded["bag"])
    last = json.loads(msgs["/coroute/plan"][-1][1].data)
    agents = {**{a: "uav" for a in last["plan"]["uavs"]}, **{a: "ugv" for a in last["plan"]["ugvs"]}}
    assert {"uav2", "ugv1"} <= set(agents)
    for agent, kind in agents.items():
        path = msgs[f"/coroute/{agent}/path"][-1][1]
        poses = [(p.pose.position.x, p.pose.position.y, p.header.stamp.sec + p.header.stamp.nanosec * 1e-9)
                 for p in path.poses]
        route = _route(last, agent, kind)
        if kind == "uav":  # after the start pose, one pose per visit and two per recharge
            assert len(poses) == 1 + len(route), agent
            assert all(_same(g, r) for g, r in zip(poses[1:], route)), agent
        else:  # a UGV's path also passes the road nodes between its stops, each at its own time
            rest = iter(poses[1:])
            assert all(any(_same(g, r) for g in rest) for r in route), agent
            assert _same(poses[-1], route[-1]), agent


def _same(pose, point):
    return abs(pose[0] - point[0]) < 1e-6 and abs(pose[1] - point[1]) < 1e-6 and abs(pose[2] - point[2]) < 1e-2


def test_sigterm_on_an_idle_domain_leaves_an_empty_readable_bag(tmp_path):
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "empty_bag"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "coroute_ros", "record", "--out", str(bag),
                          "--domain-id", str((DOMAIN + 1) % 100)], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = iter(p.stdout.readline, "")
        assert any("coroute record: recording" in line for line in lines)  # subscribed: the start line
        p.send_signal(signal.SIGTERM)
        assert p.wait(20.0) == 0
    finally:
        if p.poll() is None:
            p.kill()
    with AnyReader([bag]) as reader:
        assert reader.message_count == 0 and list(reader.messages()) == []


@pytest.mark.skipif(interfaces.STATUS.startswith("/"),
                    reason="topic names are still absolute (relative names make them movable)")
def test_namespace_records_that_mission_only(tmp_path):
    from nav_msgs.msg import Path as PathMsg
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import String

    domain = (DOMAIN + 2) % 100
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
    bag = tmp_path / "team_a_bag"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "coroute_ros", "record", "--out", str(bag), "--namespace", "/team_a",
                          "--domain-id", str(domain)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    rclpy.init(args=[])
    nodes = []
    try:
        assert any("coroute record: recording" in line for line in iter(p.stdout.readline, ""))
        for ns in ("/team_a", "/team_b", "/"):  # two missions beside ours, one in the root
            node = rclpy.create_node("fake_planner", namespace=ns)
            node.create_publisher(String, interfaces.STATUS,
                                  interfaces.LATCHED).publish(String(data=f'{{"ns": "{ns}"}}'))
            node.create_publisher(PathMsg, interfaces.path_topic("uav0"), interfaces.LATCHED).publish(PathMsg())
            nodes.append(node)
        end = time.monotonic() + 3.0  # the recorder finds the paths by polling, every 0.2 s
        while time.monotonic() < end:
            for node in nodes:
                rclpy.spin_once(node, timeout_sec=0.05)
        p.send_signal(signal.SIGINT)
        assert p.wait(20.0) == 0
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown()
        if p.poll() is None:
            p.kill()
    with AnyReader([bag]) as reader:
        got = sorted((c.topic, c.msgcount) for c in reader.connections)
    assert got == [("/team_a/coroute/status", 1), ("/team_a/coroute/uav0/path", 1)]
