"""Every example line of docs/ROS.md that uses --ros-args, `ros2 param set` or a namespace works with
the coroute equivalents here (`ros2 run coroute_ros X` -> `coroute X`, `ros2 param` -> `coroute param`)."""
import os
import re
import shlex
import subprocess
import time

import pytest

from ros_faults import PY, ROOT, domain_for

pytest.importorskip("rclpy")

DOC = ROOT / "docs" / "ROS.md"


def example_lines() -> list:
    """Shell lines of the doc's code blocks that use --ros-args, ros2 param set or a namespace."""
    lines, inside = [], False
    for line in DOC.read_text().splitlines():
        if line.startswith("```"):
            inside = line.strip() == "```sh"
            continue
        if inside and re.search(r"--ros-args|ros2 param set|--namespace|__ns:=", line):
            lines.append(line.split("  #")[0].strip())
    return lines


def as_coroute(line: str, tmp) -> tuple:
    """(argv, background) of a doc line, with ros2 commands replaced by their coroute equivalents."""
    background = line.endswith("&")
    line = line.rstrip("&").strip()
    line = line.replace("ros2 run coroute_ros ", "coroute ").replace("ros2 param ", "coroute param ")
    argv = shlex.split(line)
    assert argv[0] == "coroute", line
    argv = [a.replace("out_dir:=run1", f"out_dir:={tmp / 'run1'}") for a in argv[1:]]
    return [PY, "-m", "coroute_ros.cli.main"] + argv, background


def test_the_docs_have_such_examples():
    lines = example_lines()
    assert any("ros2 param set" in x for x in lines) and any("__ns:=/team_a" in x for x in lines)
    assert any("--namespace /team_a" in x for x in lines) and any("--params-file" in x for x in lines)


def test_every_ros_args_param_and_namespace_example_works(tmp_path):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_for(43)),
               PYTHONUNBUFFERED="1")
    started, commands, results = [], [], []
    try:
        for i, line in enumerate(example_lines()):
            argv, background = as_coroute(line, tmp_path)
            if argv[3] in ("planner", "fleet") and not background:
                background = True  # `ros2 run` of a node runs until stopped
            if background:
                log = open(tmp_path / f"node{i}.log", "w")
                started.append((subprocess.Popen(argv, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT),
                                line, log))
                continue
            if argv[3] == "param":
                argv += ["--timeout", "40"]
            elif argv[3] in ("tasks", "team", "status"):
                argv += ["--timeout", "40"]
            commands.append((line, argv))
        # the commands, once every node is started: all at once (each one waits for its node), then
        # again one by one for those that failed
        first = [(line, argv, subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                               stderr=subprocess.STDOUT, text=True)) for line, argv in commands]
        for line, argv, p in first:
            try:
                out, _ = p.communicate(timeout=120)
            except subprocess.TimeoutExpired:
                p.kill()
                out, _ = p.communicate()
            code = p.returncode
            for _ in range(2):  # a node started by an earlier line may still be planning its first plan
                if code == 0:
                    break
                time.sleep(2.0)
                r = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
                code, out = r.returncode, r.stdout + r.stderr
            results.append((line, code, out))
        for p, line, _ in started:
            assert p.poll() is None, f"{line!r} exited with {p.returncode}"
    finally:
        from coroute_ros.ros.processes import stop_processes
        stop_processes([p for p, _, _ in started], [log for _, _, log in started])
    failed = [(line, code, out[-400:]) for line, code, out in results if code != 0]
    assert not failed, failed
    assert len(results) >= 5
