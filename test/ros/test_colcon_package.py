"""The package as colcon builds it on a ROS install: `colcon build` in a temporary workspace gives the
layout `ros2 run` and the ament index rely on, and `colcon test` runs pytest (not unittest's "Ran 0
tests"). colcon comes from requirements.txt (scripts/bootstrap.sh installs it)."""
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_FILES = ["setup.py", "setup.cfg", "package.xml", "pytest.ini", "resource", "config", "models", "coroute_ros",
                 "test"]


def _colcon():
    exe = shutil.which("colcon", path=str(Path(sys.executable).parent)) or shutil.which("colcon")
    if exe is None:
        pytest.fail("colcon is not installed: scripts/bootstrap.sh installs it (requirements.txt)")
    return exe


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp("colcon_ws")
    src = ws / "src" / "coroute_ros"
    src.mkdir(parents=True)
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    for name in PACKAGE_FILES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=skip)
        else:
            shutil.copy2(ROOT / name, src / name)
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")}
    env["COLCON_HOME"] = str(ws / ".colcon")  # no user defaults
    colcon = _colcon()
    common = ["--base-paths", "src", "--build-base", "build", "--install-base", "install"]
    build = subprocess.run([colcon, "build", *common], cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    return {"ws": ws, "env": env, "colcon": colcon, "common": common, "prefix": ws / "install" / "coroute_ros"}


def test_build_installs_what_ros2_run_and_the_ament_index_need(workspace):
    prefix = workspace["prefix"]
    for exe in ("planner", "fleet", "mock_fleet", "coroute"):
        path = prefix / "lib" / "coroute_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), path
    share = prefix / "share" / "coroute_ros"
    assert (share / "package.xml").read_text() == (ROOT / "package.xml").read_text()
    assert (share / "config" / "planner.yaml").is_file() and (share / "config" / "fleet.yaml").is_file()
    assert (share / "models" / "coroute_drl.pt").stat().st_size == (ROOT / "models" / "coroute_drl.pt").stat().st_size
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "coroute_ros").is_file()
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    # what `ros2 run coroute_ros coroute` does on a sourced install: the installed copy, found by the index
    env = dict(workspace["env"], AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site))
    probe = ("import coroute_ros\n"
             "from ament_index_python.packages import get_package_share_directory\n"
             "print(coroute_ros.__file__)\n"
             "print(get_package_share_directory('coroute_ros'))\n")
    r = subprocess.run([sys.executable, "-c", probe], cwd=workspace["ws"], env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    module_file, share_dir = r.stdout.split()
    assert Path(module_file).is_relative_to(site) and Path(share_dir) == share
    r = subprocess.run([str(prefix / "lib" / "coroute_ros" / "coroute"), "record", "--help"], cwd=workspace["ws"],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "--namespace" in r.stdout, r.stderr


def test_colcon_test_runs_pytest(workspace):
    w = workspace
    r = subprocess.run([w["colcon"], "test", *w["common"], "--pytest-args", "test/bags/test_bags.py"], cwd=w["ws"],
                       env=w["env"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    report = w["ws"] / "build" / "coroute_ros" / "pytest.xml"
    assert report.is_file(), "colcon did not run pytest: " + r.stdout + r.stderr
    suite = ET.parse(report).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    assert int(suite.get("tests")) >= 5 and suite.get("failures") == "0" and suite.get("errors") == "0"
    assert any(case.get("classname", "").endswith("test_bags") for case in suite.iter("testcase"))
