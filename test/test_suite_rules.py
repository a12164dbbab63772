"""The suite's own rules (test/conftest.py): a test skipped because a module could not be imported
fails the run, so a broken install or a broken project module never passes green."""
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent


def run_pytest(folder: Path, test_text: str) -> int:
    shutil.copy(HERE / "conftest.py", folder / "conftest.py")
    (folder / "test_example.py").write_text(test_text)
    return subprocess.run([sys.executable, "-m", "pytest", str(folder), "-q", "-p", "no:cacheprovider"],
                          capture_output=True, text=True, cwd=folder, timeout=120).returncode


def test_a_skip_for_a_missing_module_fails_the_run(tmp_path):
    at_import = "import pytest\npytest.importorskip('coroute_ros.no_such_module')\n\ndef test_x():\n    pass\n"
    assert run_pytest(tmp_path, at_import) == 2  # an error while collecting
    in_a_test = "import pytest\n\ndef test_x():\n    pytest.importorskip('coroute_ros.no_such_module')\n"
    assert run_pytest(tmp_path, in_a_test) == 1


def test_other_skips_and_passes_do_not(tmp_path):
    text = "import pytest\n\ndef test_x():\n    pytest.skip('needs a device')\n\ndef test_y():\n    pass\n"
    assert run_pytest(tmp_path, text) == 0
