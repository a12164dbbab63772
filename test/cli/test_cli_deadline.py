"""A ROS subcommand ends by its --timeout even when the middleware blocks (CI once saw
`coroute tasks add --timeout 15` print nothing for 60 s). The blocking is made real in a child
process: a shutdown or an init that sleeps, and a call that blocks while it holds the GIL."""
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOMAIN = 1 + (os.getpid() * 11 + 29) % 100


def _run(script: str, timeout: float = 60.0):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(DOMAIN))
    env.pop("PYTHONFAULTHANDLER", None)
    start = time.monotonic()
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=timeout)
    return r, time.monotonic() - start


def test_a_blocking_call_that_frees_the_gil_ends_with_one_line_and_the_code():
    r, took = _run("""
        import time
        from coroute_ros.cli._watchdog import Watchdog
        w = Watchdog("coroute demo-step")
        w.doing = "doing a thing"
        w.arm(0.3, code=3)
        time.sleep(30)
    """)
    assert r.returncode == 3 and took < 10
    assert r.stderr.strip().splitlines() == [
        "coroute demo-step: error: the ROS middleware was still doing a thing after 0 s; gave up "
        "(PYTHONFAULTHANDLER=1 shows where)"]


def test_a_blocking_call_that_holds_the_gil_is_still_ended_with_its_stack():
    # a foreign function called through PyDLL keeps the GIL, as a C extension that never releases it
    r, took = _run("""
        import ctypes
        from coroute_ros.cli import _watchdog
        _watchdog.HARD_STOP_AFTER_S = 0.3
        w = _watchdog.Watchdog("coroute demo-step")
        w.arm(0.3)
        ctypes.PyDLL(None).sleep(30)
    """)
    assert r.returncode != 0 and took < 10
    assert "Timeout" in r.stderr and "<string>" in r.stderr  # faulthandler's dump names the blocked line


def test_a_disarmed_watchdog_lets_the_process_run_and_exit_normally():
    r, took = _run("""
        import time
        from coroute_ros.cli import _watchdog
        _watchdog.HARD_STOP_AFTER_S = 0.1
        w = _watchdog.Watchdog("coroute demo-step")
        w.arm(0.3)
        w.disarm()
        time.sleep(1.0)
        print("done")
    """)
    assert (r.returncode, r.stdout, r.stderr) == (0, "done\n", "")


rclpy = pytest.importorskip("rclpy")


def test_a_shutdown_that_blocks_keeps_the_printed_answer_and_its_exit_code():
    r, took = _run(f"""
        import sys, time
        from coroute_ros.cli import _ros
        from coroute_ros.cli.main import main
        from coroute_ros.ros.client import Client
        _ros.TEARDOWN_S = 0.5
        Client.destroy_node = lambda self: time.sleep(60)
        sys.exit(main(["tasks", "add", "--aerial", "t9", "1", "2", "--timeout", "1", "--domain-id", "{DOMAIN}"]))
    """)
    assert r.returncode == 2 and took < 20, (r.stdout, r.stderr)
    assert r.stdout.startswith("coroute tasks: no planner answered within 1 s")
    assert r.stderr.strip() == ("coroute tasks: warning: the ROS middleware was still shutting the node down after "
                                "0 s; exited anyway (PYTHONFAULTHANDLER=1 shows where)")


def test_a_start_that_blocks_ends_by_the_timeout_with_what_it_was_doing():
    r, took = _run(f"""
        import sys, time
        import rclpy
        from coroute_ros.cli import _ros
        from coroute_ros.cli.main import main
        _ros.STARTUP_GRACE_S = 0.5
        rclpy.init = lambda **kw: time.sleep(60)
        sys.exit(main(["status", "--timeout", "1", "--domain-id", "{DOMAIN}"]))
    """)
    assert r.returncode == 2 and took < 20, (r.stdout, r.stderr)
    assert r.stdout == ""
    assert r.stderr.strip() == ("coroute status: error: the ROS middleware was still starting up after 2 s; gave up "
                                "(PYTHONFAULTHANDLER=1 shows where)")
