#!/usr/bin/env bash
# Reproduce the paper's Tables 1-4 (suites table1..table4) into bench/results/<suite>/, then
# regenerate docs/RESULTS.md and the README's table from them. On 2 CPU cores N=10 takes a few hours
# (each bilevel method runs 10 s an instance).
# Usage: bench/run_paper_tables.sh [N=10] [JOBS=2]      METHODS=... to choose the methods
# Resumable: rows already in a suite's results.csv are skipped, so a run can be stopped and started
# again, and other methods added later into the same folder.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
N="${1:-10}"
JOBS="${2:-2}"
PY=.venv/bin/python
METHODS="${METHODS:-greedy-construct,bilevel-gls,bilevel-ts,bilevel-sa,drl-greedy,drl:samples=1024}"
for suite in table1 table2 table3 table4; do
  "$PY" -m coroute_ros bench --suite "$suite" --instances "$N" --methods "$METHODS" --jobs "$JOBS" \
    --no-progress --out "bench/results/$suite" > /dev/null
done
"$PY" bench/make_results_doc.py
