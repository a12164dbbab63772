"""Print the measured tables of docs/RESULTS.md from bench/results/<suite>/results.csv.

Usage: .venv/bin/python bench/make_results_doc.py [RESULTS_DIR]   (default bench/results)
Also refreshes each suite's summary.md and plots/ (the same as `coroute bench --report DIR`).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from coroute_ros.bench.optimum import append_to_report  # noqa: E402
from coroute_ros.bench.runner import CSV_NAME, read_rows  # noqa: E402
from coroute_ros.bench.suites import SUITES  # noqa: E402
from coroute_ros.bench.summary import compute, markdown, write_report  # noqa: E402

root = Path(sys.argv[1] if len(sys.argv) > 1 else "bench/results")
for name, suite in SUITES.items():
    if name == "smoke":
        continue
    d = root / name
    rows = read_rows(d / CSV_NAME)
    if not rows:
        continue
    write_report(d)
    append_to_report(d, rows)  # suites with an exact reference: the optimality gaps too
    print(f"## {name}: {suite.description}\n")
    print(markdown(compute(rows), include_paper=True, level=3))
    print(f"Box plots: {', '.join(f'`{p}`' for p in sorted(str(q) for q in (d / 'plots').glob('*.png')))}\n")
