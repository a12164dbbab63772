"""Shared test fixtures. Tests of the core never need ROS."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))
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
_import_skips: list = []


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    return str(longrepr[-1]) if isinstance(longrepr, tuple) else str(longrepr)


def _note_skip(report) -> None:
    if report.skipped and "could not import" in _skip_reason(report):
        _import_skips.append(f"{report.nodeid or report.fspath}: {_skip_reason(report)}")


def pytest_collectreport(report):
    _note_skip(report)


def pytest_runtest_logreport(report):
    _note_skip(report)


def pytest_terminal_summary(terminalreporter):
    for line in _import_skips:
        terminalreporter.write_line(f"FAILED (skipped for a missing module) {line}", red=True)


def pytest_sessionfinish(session, exitstatus):
    if _import_skips and session.exitstatus in (0, 5):  # 5: nothing else was collected
        session.exitstatus = 1
