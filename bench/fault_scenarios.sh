#!/usr/bin/env bash
# The fault targets: every fault scenario of test/ros/test_ros_faults.py RUNS times in a row with
# a CPU burner beside it; prints pass counts and the fleet's hold after a planner restart.
# Usage: bench/fault_scenarios.sh [RUNS=5] [OUT=bench/results/faults]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
runs="${1:-5}"; out="${2:-bench/results/faults}"
mkdir -p "$out"; out="$(cd "$out" && pwd)"; : > "$out/measurements.jsonl"; : > "$out/runs.txt"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST COROUTE_FAULT_LOG="$out/measurements.jsonl"
timeout 3600 sh -c 'while :; do :; done' &
burner=$!
trap 'kill $burner 2>/dev/null || true' EXIT
for i in $(seq 1 "$runs"); do
  start=$(date +%s)
  if .venv/bin/python -m pytest test/ros/test_ros_faults.py -q -p no:cacheprovider -rA > "$out/run$i.log" 2>&1; then r=pass; else r=FAIL; fi
  echo "run $i: $r in $(( $(date +%s) - start )) s: $(tail -1 "$out/run$i.log")" | tee -a "$out/runs.txt"
done
.venv/bin/python - "$out" <<'PY'
import json, sys, collections
out = sys.argv[1]
passed = collections.Counter()
for i in range(1, 100):
    try:
        text = open(f"{out}/run{i}.log").read()
    except FileNotFoundError:
        break
    for line in text.splitlines():
        if line.startswith("PASSED "):
            passed[line.split()[1]] += 1
rows = [json.loads(l) for l in open(f"{out}/measurements.jsonl")]
holds = sorted(r["after_restart_s"] for r in rows if r["what"] == "planner_restart_hold")
summary = {"runs": i - 1, "passed": dict(passed), "hold_after_planner_restart_s": holds}
json.dump(summary, open(f"{out}/summary.json", "w"), indent=1)
print(json.dumps(summary, indent=1))
PY
