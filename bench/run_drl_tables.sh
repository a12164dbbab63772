#!/usr/bin/env bash
# The learned planner's benchmark (issue 3): greedy-construct, DRL greedy and DRL(1024) on N seeded
# instances per configuration (default 100) at U15G5, U45G15 (table1) and U75G25 (table2), teams
# 1-1, 2-1, 2-2, 4-2; DRL(10240) and DRL(1024) without the local search on the first M (default 20).
# Usage: bench/run_drl_tables.sh [N] [M] [JOBS]    results in bench/results/drl/<suite>/, resumable
# Then: .venv/bin/python bench/drl_table.py        (the README table)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
N="${1:-100}"
M="${2:-20}"
JOBS="${3:-2}"
PY=.venv/bin/python
run() {  # suite configs instances methods
  "$PY" -m coroute_ros bench --suite "$1" --configs "$2" --instances "$3" --methods "$4" --jobs "$JOBS" \
    --out "bench/results/drl/$1" > /dev/null
}
for spec in "table1 U15G5" "table1 U45G15" "table2 U75G25"; do
  set -- $spec
  run "$1" "$2" "$N" greedy-construct,drl-greedy,drl:samples=1024
  run "$1" "$2" "$M" drl:samples=1024:polish=0,drl:samples=10240
done
"$PY" bench/drl_table.py
