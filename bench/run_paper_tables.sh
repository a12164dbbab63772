#!/usr/bin/env bash
# Re-run the measurements in docs/RESULTS.md (2 shared CPU cores: a few hours for N=10 everywhere).
# Usage: bench/run_paper_tables.sh [N] [JOBS]     results in bench/results/<suite>/
# Resumable: rerunning skips (config, instance, method) rows already in each results.csv, so DRL
# rows can be added later with e.g.
#   coroute bench --suite table1 --instances N --methods drl:samples=1024,drl:samples=10240 --out bench/results/table1
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
N="${1:-10}"
JOBS="${2:-2}"
PY=.venv/bin/python
METHODS=greedy-construct,bilevel-gls,bilevel-ts,bilevel-sa
for suite in table1 table2 table3 table4; do
  "$PY" -m coroute_ros bench --suite "$suite" --instances "$N" --methods "$METHODS" --jobs "$JOBS" \
    --out "bench/results/$suite" > /dev/null
done
"$PY" bench/make_results_doc.py > docs/RESULTS.tables.md
echo "tables written to docs/RESULTS.tables.md (paste into docs/RESULTS.md)"
