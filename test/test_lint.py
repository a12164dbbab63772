"""The lint ament_python packages run as tests (flake8, pep257), here with ruff and the project's
ruff.toml: pyflakes, pycodestyle and pep257's docstring layout over the package, tests and bench."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_code_passes_the_lint():
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "coroute_ros", "test", "bench",
                        "setup.py"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
