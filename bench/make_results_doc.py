"""Write docs/RESULTS.md from the latest result of each suite in bench/results/ (and the README's
results table between its markers); refreshes each suite folder's summary.md and plots/ on the way.

Usage: .venv/bin/python bench/make_results_doc.py [RESULTS_DIR]   (default bench/results; run from the repository root)
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from coroute_ros.bench.results_doc import write  # noqa: E402

root = sys.argv[1] if len(sys.argv) > 1 else "bench/results"
for path in write(root):
    print(f"wrote {path}")
