"""Shared test fixtures and the suite's rules. The folders mirror the package's layers (README,
Layout); tests of the core never need ROS. Markers: `ros` (every test under ros/: real rclpy
processes over DDS) and `slow` (a test file that takes tens of seconds); `-m "not ros"` runs the
core alone."""
import os
import sys

import pytest

# the suite's helpers (builders, fake environment, ROS process harnesses) are plain modules
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "helpers"))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

try:  # keep torch from fighting the other test processes for the two cores
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass


@pytest.fixture
def tiny():
    from builders import tiny_instance

    return tiny_instance


# ---- a skip for a missing module fails the run ----------------------------------------------------
# Every module the tests import is a pinned requirement that ./run_tests.sh installs: a test skipped
# because one could not be imported is a broken install or a broken project module, never a pass.
def _skip_reason(report) -> str:
    longrepr = report.longrepr
    return str(longrepr[-1]) if isinstance(longrepr, tuple) else str(longrepr)


def _fail_a_skip_for_a_missing_module(report) -> None:
    if report.skipped and "could not import" in _skip_reason(report):
        reason = _skip_reason(report)
        report.outcome = "failed"
        report.longrepr = f"skipped for a missing module, which this suite never allows: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_a_skip_for_a_missing_module(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_a_skip_for_a_missing_module(outcome.get_result())


# ---- markers ---------------------------------------------------------------------------------------
ROS_FOLDER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "ros") + os.sep


def pytest_collection_modifyitems(config, items):
    for item in items:
        if str(item.fspath).startswith(ROS_FOLDER):
            item.add_marker(pytest.mark.ros)
            item.add_marker(pytest.mark.slow)
