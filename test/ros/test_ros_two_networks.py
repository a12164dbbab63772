"""Across machines (docs/ROS.md, Deployment): the planner on a ground station and the mock fleet on
the vehicles, each in a network namespace of its own, joined by a veth pair with private addresses,
so DDS runs over a real interface and discovers by multicast (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET).
Mid-mission the link is cut for longer than the fleet's hold_timeout, the planner's lost_timeout and
Fast DDS's participant lease, and a task is added at the ground station meanwhile: the fleet flies
on alone and keeps its events, the planner keeps the task queued and marks nobody lost, and once
the link is back the events arrive, the task is folded in at the next recharge event, and the
mission completes with no task visited twice and an executed mission that passes `coroute check`.

Needs root (ip netns). Without it the test is skipped, except under CI (CI is set), which runs as
root: there it fails rather than skip."""
import json
import os
import shutil
import signal
import subprocess
import time
import uuid

import pytest

from coroute_ros.problem.generator import generate
from coroute_ros.problem.params import VehicleParams
from ros_faults import PY, ROOT, Mission, aerial_visits

pytest.importorskip("rclpy")

SUBNET = "10.213.0"  # the veth pair's own /24, inside the two namespaces this test makes (nothing else is there)
HOLD_TIMEOUT_S = 4.0
LOST_TIMEOUT_S = 3.0
CUT_S = 25.0  # longer than both, and than Fast DDS's participant lease (20 s): each side forgets the other
CUT_AT_S = 3000.0  # mission seconds: well into the 255-min mission, well before its end
# U15G5 seed 1, 2-1, greedy-construct: 255 mission minutes, about 50 wall seconds at this speed
FLEET = {"speedup": 300.0, "ack_timeout": 2.0, "hold_timeout": HOLD_TIMEOUT_S}
PLANNER = {"method": "greedy-construct", "lost_timeout": LOST_TIMEOUT_S}
# DDS as between two machines: discovery by multicast on the interface, and every byte over UDP (the two
# namespaces share this machine's /dev/shm, where Fast DDS's shared-memory transport would go)
DDS = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def _ip(*args):
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, f"ip {' '.join(args)}: {r.stderr.strip()}"


class TwoHosts:
    """A ground station and a vehicle network: two network namespaces joined by a veth pair, each end
    with an address of SUBNET; names unique to this run. `cut()` and `restore()` take the link down
    and up; `close()` removes both namespaces (and with them the pair)."""

    def __init__(self):
        tag = f"{os.getpid() % 10000:04d}{uuid.uuid4().hex[:4]}"
        self.ns = {"ground": f"coroute-gs-{tag}", "fleet": f"coroute-fl-{tag}"}
        self.dev = {"ground": f"crgs{tag}", "fleet": f"crfl{tag}"}  # interface names: 15 characters at most
        self.made = []

    def up(self):
        for side in ("ground", "fleet"):
            _ip("netns", "add", self.ns[side])
            self.made.append(self.ns[side])
        _ip("link", "add", self.dev["ground"], "type", "veth", "peer", "name", self.dev["fleet"])
        for host, side in enumerate(("ground", "fleet"), start=1):
            ns, dev = self.ns[side], self.dev[side]
            _ip("link", "set", dev, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{SUBNET}.{host}/24", "dev", dev)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "up")

    def run(self, side) -> list:
        """The argv prefix that runs a command on `side`'s network."""
        return ["ip", "netns", "exec", self.ns[side]]

    def cut(self):
        _ip("-n", self.ns["ground"], "link", "set", self.dev["ground"], "down")

    def restore(self):
        _ip("-n", self.ns["ground"], "link", "set", self.dev["ground"], "up")

    def close(self):
        """Remove the namespaces; a process of this test still in one is killed first, then named."""
        left = []
        for ns in self.made:
            r = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True, timeout=30)
            for pid in r.stdout.split():
                left.append(f"{ns}: {pid}")
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (ProcessLookupError, ValueError):
                    pass
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        assert not left, f"processes left running in the namespaces: {left}"


@pytest.fixture
def hosts():
    if os.geteuid() != 0 and not os.environ.get("CI"):
        pytest.skip("needs root for ip netns (CI runs it as root)")
    assert shutil.which("ip"), "needs iproute2's ip"
    h = TwoHosts()
    try:
        h.up()
        yield h
    finally:
        h.close()


def _json(path) -> dict:
    """A state file (written atomically), or {} before it exists."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def test_a_mission_across_two_networks_survives_a_cut_longer_than_hold_timeout(hosts, tmp_path):
    path = tmp_path / "instance.json"
    inst = generate(15, 5, 2, 1, seed=1, params=VehicleParams(battery_reserve=0.1))
    inst.save(path)
    g, a = next(t for t in inst.tasks if t.is_ground), next(t for t in inst.tasks if not t.is_ground)
    new = ("n0", (g.x + a.x) / 2, (g.y + a.y) / 2)  # half way to a task in reach: in reach
    m = Mission(tmp_path, 53, {**PLANNER, "instance_file": str(path)}, FLEET, env=DDS,
                wrap={"planner": hosts.run("ground"), "fleet": hosts.run("fleet")})
    fleet_file, planner_file = tmp_path / "fleet.json", tmp_path / "mission.json"

    def fleet():
        return _json(fleet_file)

    def operator(*args, timeout=20.0):
        """A `coroute` command at the ground station (its network, the mission's domain)."""
        return subprocess.run([*hosts.run("ground"), PY, "-m", "coroute_ros.cli.main", *args, "--domain-id",
                               str(m.domain), "--timeout", "10"], cwd=ROOT, env=m.env, capture_output=True,
                              text=True, timeout=timeout + 20)

    try:
        started = time.monotonic()
        m.start("fleet")  # waits for the first plan
        m.start("planner")
        # cut between two replans: a cut while the fleet holds for one is the case the link does not survive
        # (docs/ROS.md, Deployment)
        def between_replans():
            f, hold = fleet(), _json(planner_file)["link"]["hold"]
            return f["fleet"]["t"] > CUT_AT_S and f["hold"] is None and (hold is None
                                                                        or hold["revision"] <= f["fleet"]["revision"])

        m.wait(between_replans, 60.0, "the mission under way at the fleet (discovered across the link), no replan "
               "under way")
        before = fleet()
        hosts.cut()
        cut = time.monotonic()
        added = operator("tasks", "add", "--aerial", *map(str, new))
        kept = []  # the fleet's unacknowledged events while the link is down
        while time.monotonic() < cut + CUT_S:
            kept.append(len(fleet().get("outbox", {}).get("unacked", [])))
            time.sleep(0.5)
        during, acked = fleet(), _json(planner_file)["link"]["inbox"]["acked"]
        hosts.restore()
        back = time.monotonic()
        cut_s = back - cut
        m.wait(lambda: _json(planner_file)["link"]["inbox"]["acked"] >= during["outbox"]["seq"], 60.0,
               "the events of the cut acknowledged")
        caught_up = time.monotonic() - back
        assert m.procs["fleet"].wait(120.0) == 0, m.log_tails()
        status = operator("status", "--json")
        took = time.monotonic() - started
    finally:
        m.close()
    print(f"mission across two networks: {took:.1f} s wall, link down {cut_s:.1f} s, the events of the cut "
          f"acknowledged {caught_up:.1f} s after it")
    # the ground station's own network kept working: the task was queued during the cut
    assert added.returncode == 0 and "queued" in added.stdout, added.stdout + added.stderr
    # the cut was real: the fleet flew on alone, and the events it sent meanwhile did not reach the planner
    assert during["fleet"]["t"] > before["fleet"]["t"] + 600.0, (before["fleet"]["t"], during["fleet"]["t"])
    assert during["outbox"]["seq"] > acked and max(kept) > 0, (during["outbox"]["seq"], acked, kept)
    assert cut_s > max(HOLD_TIMEOUT_S, LOST_TIMEOUT_S)
    end = fleet()
    assert end["complete"] and end["verdict"]["complete"], end.get("verdict")
    assert end["fleet"]["violations"] == [], end["fleet"]["violations"]
    assert end["outbox"]["unacked"] == [], "events never acknowledged"
    assert "BROKEN" not in m.log("fleet"), m.log("fleet")[-2000:]
    executed = {"instance": json.loads((tmp_path / "executed_instance.json").read_text()),
                "plan": json.loads((tmp_path / "executed_plan.json").read_text())}
    visits = aerial_visits(executed)
    assert len(visits) == len(set(visits)), f"visited twice: {sorted(v for v in visits if visits.count(v) > 1)}"
    assert "n0" in visits, "the task added during the cut was never flown"
    assert end["fleet"]["revision"] >= 2
    r = m.check_executed()
    assert r.returncode == 0, r.stdout + r.stderr
    # the planner, asked at the ground station: complete, every task visited, nobody lost for the silence
    assert status.returncode == 0, status.stdout + status.stderr
    st = json.loads(status.stdout.strip().splitlines()[-1])
    assert st["mission_complete"] and st["remaining"] == 0 and st["visited"] == st["tasks"], st
    assert st["lost"] == [], st["lost"]
