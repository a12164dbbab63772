"""Mission bags without ROS: the rosbag2/MCAP writer, read back with rosbags, and the topic selection."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from coroute_ros.bags.names import TopicSelection, resolve, validate_namespace
from coroute_ros.bags.writer import BagError, MissionBag, OfferedQos
from coroute_ros.problem.errors import InputError

rosbags = pytest.importorskip("rosbags")
ENV = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}


def _cdr_string(text):
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    return bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String"))


def test_a_bag_reads_back_with_types_counts_and_offered_qos(tmp_path):
    from rosbags.highlevel import AnyReader

    bag = MissionBag(tmp_path / "b")
    latched = OfferedQos(durability="transient_local", depth=1)
    bag.add_topic("/coroute/plan", "std_msgs/msg/String", [latched])
    bag.add_topic("/coroute/fleet/events", "std_msgs/msg/String", [OfferedQos(depth=200), OfferedQos(depth=10)])
    for k in range(3):
        bag.write("/coroute/fleet/events", 1_000 + k, _cdr_string(f"e{k}"))
    bag.write("/coroute/plan", 2_000, _cdr_string("p"))
    bag.close()
    bag.close()  # closing twice is harmless (signal handler and finally both may)
    assert (tmp_path / "b" / "metadata.yaml").is_file()
    with AnyReader([tmp_path / "b"]) as reader:
        conns = {c.topic: c for c in reader.connections}
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype).data) for c, t, raw in reader.messages()]
    assert got == [("/coroute/fleet/events", 1000, "e0"), ("/coroute/fleet/events", 1001, "e1"),
                   ("/coroute/fleet/events", 1002, "e2"), ("/coroute/plan", 2000, "p")]
    assert conns["/coroute/plan"].msgtype == "std_msgs/msg/String"
    (q,) = conns["/coroute/plan"].ext.offered_qos_profiles
    assert (q.reliability.name, q.durability.name, q.depth) == ("RELIABLE", "TRANSIENT_LOCAL", 1)
    assert q.deadline.sec == 9223372036 and q.deadline.nsec == 854775807  # rmw's infinite, as rosbag2 writes it
    assert [p.depth for p in conns["/coroute/fleet/events"].ext.offered_qos_profiles] == [200, 10]
    mcap = (tmp_path / "b" / "b.mcap").read_bytes()
    assert mcap[:8] == b"\x89MCAP0\r\n" and mcap[-8:] == b"\x89MCAP0\r\n" and b"ros2" in mcap[:40]
    meta = (tmp_path / "b" / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in meta and "message_count: 4" in meta


def test_the_bag_refuses_what_it_cannot_write(tmp_path):
    (tmp_path / "old").mkdir()
    with pytest.raises(InputError, match="--out"):
        MissionBag(tmp_path / "old")
    with pytest.raises(InputError, match="no such folder"):
        MissionBag(tmp_path / "missing" / "b")
    bag = MissionBag(tmp_path / "b")
    with pytest.raises(BagError, match="/x: message type"):
        bag.add_topic("/x", "no_msgs/msg/Nothing", [])
    with pytest.raises(BagError, match="not registered"):
        bag.write("/y", 1, b"")
    bag.close()


def test_names_go_under_the_namespace():
    assert validate_namespace("/") == "/" and validate_namespace("") == "/"
    assert validate_namespace("team_a") == "/team_a" and validate_namespace("/a/b/") == "/a/b"
    for bad in ("/a b", "/1a", "/a__b", "/a//b"):
        with pytest.raises(InputError, match="--namespace"):
            validate_namespace(bad)
    assert resolve("/", "coroute/plan") == "/coroute/plan"
    assert resolve("/team_a", "coroute/plan") == "/team_a/coroute/plan"
    assert resolve("/team_a", "/clock") == "/clock"  # absolute names stay


def test_the_selection_finds_agents_as_they_appear():
    sel = TopicSelection("/team_a", {"coroute/plan": "std_msgs/msg/String", "/clock": "rosgraph_msgs/msg/Clock"},
                         ["coroute/{agent}/path", "coroute/{agent}/odom"])
    assert sel.fixed == {"/team_a/coroute/plan": "std_msgs/msg/String", "/clock": "rosgraph_msgs/msg/Clock"}
    assert sel.wants("/team_a/coroute/uav7/path") and sel.agent_of("/team_a/coroute/uav7/odom") == "uav7"
    assert not sel.wants("/coroute/uav7/path")  # another mission's
    assert not sel.wants("/team_a/coroute/fleet/state/path") and not sel.wants("/team_a/coroute/tasks")
    assert sel.agent_of("/team_a/coroute/plan") is None


def test_the_bag_writer_and_record_help_need_no_rclpy(tmp_path):
    code = ("import sys, contextlib, io\n"
            "import coroute_ros.bags.writer, coroute_ros.bags.names\n"
            "from coroute_ros.cli.main import main\n"
            "out = io.StringIO()\n"
            "with contextlib.redirect_stdout(out):\n"
            "    try:\n"
            "        main(['record', '--help'])\n"
            "    except SystemExit as e:\n"
            "        assert e.code == 0\n"
            "assert '--namespace' in out.getvalue() and '--out' in out.getvalue()\n"
            "assert 'rclpy' not in sys.modules, 'rclpy imported'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path, env=ENV)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "coroute_ros", "record", "--out", str(tmp_path), "--duration", "1"],
                       capture_output=True, text=True, timeout=60, env=ENV)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--out" in r.stderr and "exists" in r.stderr
