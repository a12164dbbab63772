"""A planner and a mock fleet as real processes over localhost DDS, a client node beside them, and the
faults a fleet has: SIGKILL and restart of either, agents that fail (the fleet's `dead`, set live as
`ros2 param set` would), signals. Shared by the fault tests (test_ros_faults.py)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PY = sys.executable


def domain_for(salt: int) -> int:
    return 1 + (os.getpid() * 7 + salt) % 100


def ros_args(params: dict, namespace: str = "") -> list:
    out = ["--ros-args"] + (["-r", f"__ns:={namespace}"] if namespace else [])
    for k, v in params.items():
        out += ["-p", f"{k}:={'true' if v is True else 'false' if v is False else v}"]
    return out


class Mission:
    """Processes started with `start(role)`, stopped by `close()`; logs under `tmp`."""

    def __init__(self, tmp: Path, salt: int, planner: dict, fleet: dict, namespace: str = "", env: dict | None = None,
                 wrap: dict | None = None):
        """`env`: more environment for the processes (it wins); `wrap`: role -> the argv its command runs under
        (e.g. `ip netns exec NS`: each role on a network of its own)."""
        tmp.mkdir(parents=True, exist_ok=True)
        self.tmp = tmp
        self.namespace = namespace
        self.domain = domain_for(salt)
        self.env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(self.domain),
                    "PYTHONUNBUFFERED": "1", **(env or {})}
        self.wrap = dict(wrap or {})
        os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(self.domain))
        self.params = {"planner": {"state_file": str(tmp / "mission.json"), "status_period": 0.2, **planner},
                       "fleet": {"state_file": str(tmp / "fleet.json"), "out_dir": str(tmp), "exit_on_complete": True,
                                 **fleet}}
        self.procs = {}
        self.logs = []
        self.starts = {"planner": 0, "fleet": 0}
        import rclpy

        from coroute_ros.ros import interfaces
        from coroute_ros.ros.client import Client
        self.interfaces = interfaces
        self.owns_rclpy = not rclpy.ok()  # several missions in one test share one rclpy context
        if self.owns_rclpy:
            rclpy.init(args=[])
        self.client = Client(f"coroute_test_faults_{salt}", follow=(interfaces.STATUS, interfaces.PLAN,
                                                                    interfaces.EXECUTED, interfaces.FLEET_STATE),
                             namespace=namespace)

    def start(self, role: str):
        self.starts[role] += 1
        log = open(self.tmp / f"{role}{self.starts[role]}.log", "w")
        self.logs.append(log)
        module = {"planner": "coroute_ros.ros.planner_node", "fleet": "coroute_ros.ros.mock_fleet_node"}[role]
        self.procs[role] = subprocess.Popen([*self.wrap.get(role, ()), PY, "-m", module]
                                            + ros_args(self.params[role], self.namespace), cwd=ROOT, env=self.env,
                                            stdout=log, stderr=subprocess.STDOUT)
        return self.procs[role]

    def fleet_heard(self) -> bool:
        """Whether this client's fleet-state subscription is matched with a publisher (the fleet's)."""
        return any(s.get_publisher_count() > 0 for s in self.client.subscriptions
                   if s.topic_name.endswith(self.interfaces.FLEET_STATE.lstrip("/")))

    def start_fleet_first(self, timeout: float = 30.0):
        """The fleet, then the planner once this client hears the fleet: the fleet waits for the first
        plan and starts at once, so a fast mission never runs ahead of what the client hears of it."""
        self.start("fleet")
        self.wait(self.fleet_heard, timeout, "the fleet's state publisher")
        return self.start("planner")

    def kill(self, role: str, sig=signal.SIGKILL):
        p = self.procs[role]
        p.send_signal(sig)
        return p.wait(20)

    def log(self, role: str) -> str:
        return "".join((self.tmp / f"{role}{i}.log").read_text() for i in range(1, self.starts[role] + 1))

    # ---- what the client sees ---------------------------------------------------------------------
    @property
    def status(self) -> dict:
        return self.client.status or {}

    @property
    def fleet_state(self) -> dict:
        return self.client.last.get(self.interfaces.FLEET_STATE) or {}

    def wait(self, pred, timeout: float, what: str):
        assert self.client.wait_for(pred, timeout), f"timed out ({timeout:.0f} s) waiting for {what}; " \
            f"status {json.dumps(self.status)[:600]}\n{self.log_tails()}"

    def log_tails(self, lines: int = 12) -> str:
        """The last lines each process wrote: what a rare failure needs to be understood."""
        out = []
        for role, n in self.starts.items():
            for i in range(1, n + 1):
                path = self.tmp / f"{role}{i}.log"
                if path.exists():
                    tail = path.read_text(errors="replace").splitlines()[-lines:]
                    out.append(f"--- {path.name}\n" + "\n".join(t[:300] for t in tail))
        return "\n".join(out)

    @property
    def executed_revision(self) -> int:
        """The revision of the fleet's executed mission (0 until the fleet has finished)."""
        return int((self.client.last.get(self.interfaces.EXECUTED) or {}).get("revision") or 0)

    def add_task(self, task: dict):
        for _ in range(10):  # a killed planner may still look subscribed for a while; a repeated id is harmless
            v = self.client.send("tasks", json.dumps({"op": "add", "tasks": [task]}), 2.0)
            if v["accepted"] is not None:
                break
        assert v["accepted"], v

    def set_fleet_param(self, name: str, value, timeout: float = 10.0, check: bool = True):
        """What `ros2 param set /coroute_mock_fleet NAME VALUE` does (VALUE a string or a float); `check`:
        assert that it was set (else a speed knob, say, may stay as it was)."""
        import rclpy
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        cli = self.client.create_client(SetParameters, "coroute_mock_fleet/set_parameters")
        try:
            if not cli.wait_for_service(timeout_sec=timeout):
                assert not check, "the fleet's parameter service is not up"
                return
            pv = (ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value) if isinstance(value, float)
                  else ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value))
            req = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
            fut = cli.call_async(req)
            end = time.monotonic() + timeout
            while not fut.done() and time.monotonic() < end:
                rclpy.spin_once(self.client, timeout_sec=0.05)
            ok = fut.done() and fut.result().results[0].successful
            assert ok or not check, "setting the fleet parameter failed"
        finally:
            self.client.destroy_client(cli)

    def executed(self, timeout: float = 90.0) -> dict:
        interfaces = self.interfaces
        self.wait(lambda: interfaces.EXECUTED in self.client.last, timeout, "the executed mission")
        self.client.spin_for(0.5)  # the planner's last status
        return self.client.last[interfaces.EXECUTED]

    def check_executed(self) -> subprocess.CompletedProcess:
        return subprocess.run([PY, "-m", "coroute_ros.cli.main", "check", str(self.tmp / "executed_instance.json"),
                               str(self.tmp / "executed_plan.json")], cwd=ROOT, capture_output=True, text=True,
                              timeout=60)

    def close(self):
        import rclpy

        from coroute_ros.ros.processes import stop_processes
        try:
            self.client.destroy_node()
        finally:
            if self.owns_rclpy and rclpy.ok():
                rclpy.shutdown()
            stop_processes(list(self.procs.values()), self.logs)


def aerial_visits(executed: dict) -> list:
    """Every visit of an aerial task in an executed mission, in order (one per visit)."""
    aerial = {t["id"] for t in executed["instance"]["tasks"] if t["kind"] == "aerial"}
    return [s["visit"] for steps in executed["plan"]["uavs"].values() for s in steps if s.get("visit") in aerial]
