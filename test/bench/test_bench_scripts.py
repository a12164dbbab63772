"""Every script in bench/ says what it reproduces and how to run it: a `Usage` line near its top."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _scripts() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "bench/*.py", "bench/*.sh"], cwd=ROOT, capture_output=True,
                             text=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        pytest.skip("not a git checkout")
    return [p for p in out.split() if "/" not in p[len("bench/"):]]


def test_every_bench_script_opens_with_its_usage_line():
    missing = [p for p in _scripts() if (ROOT / p).exists()
               and "usage" not in "\n".join((ROOT / p).read_text().splitlines()[:40]).lower()]
    assert not missing, f"bench scripts without a Usage line in their first 40 lines: {missing}"
