"""Print the README's table of the learned planner from bench/results/drl/<suite>/results.csv
(written by bench/run_drl_tables.sh): mean mission time (min) and median seconds per instance,
the paper's DRL(10240) and issue 3's target for DRL(1024).

Usage: .venv/bin/python bench/drl_table.py [RESULTS_DIR]    (default bench/results/drl)
"""
import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from coroute_ros.bench.paper import PAPER  # noqa: E402

COLUMNS = [("greedy-construct", "greedy-construct"), ("DRL greedy", "drl-greedy"),
           ("DRL(1024)", "drl:samples=1024"), ("DRL(1024) no polish", "drl:samples=1024:polish=0"),
           ("DRL(10240)", "drl:samples=10240")]
# issue 3's quality targets (U15G5, U45G15): at or below the paper's DRL(10240) with one UGV,
# at most 0.80x of it with two
TARGET_FACTOR = {"1-1": 1.0, "2-1": 1.0, "2-2": 0.8, "4-2": 0.8}
TARGET_SIZES = ("U15G5", "U45G15")


def load(root: Path):
    minutes = defaultdict(lambda: defaultdict(dict))  # config -> method -> {instance: min}
    seconds = defaultdict(lambda: defaultdict(list))
    failed = defaultdict(int)
    for path in sorted(root.glob("*/results.csv")):
        for row in csv.DictReader(path.open()):
            if row["status"] != "ok":
                failed[row["config"], row["method"]] += 1
                continue
            minutes[row["config"]][row["method"]][int(row["instance"])] = float(row["mission_time_min"])
            seconds[row["config"]][row["method"]].append(float(row["seconds"]))
    return minutes, seconds, failed


def main():
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "bench/results/drl")
    minutes, seconds, failed = load(root)
    head = " | ".join(f"{c} (N)" if k.endswith(("10240", "polish=0")) else c for c, k in COLUMNS)
    print(f"| config | N | {head} | paper DRL(10240) | target for DRL(1024) | met | DRL(1024) / greedy-construct |")
    print("|---" * (len(COLUMNS) + 6) + "|")
    for config in sorted(minutes, key=lambda c: (int(c.split("G")[0][1:]), c)):
        m = minutes[config]
        if "drl:samples=1024" not in m:
            continue
        cells = []
        for _, key in COLUMNS:
            if key not in m:
                cells.append("-")
                continue
            v = m[key]
            n = f", N={len(v)}" if key.endswith(("10240", "polish=0")) else ""
            t = f" ({statistics.median(seconds[config][key]):.2f} s{n})" if key.startswith("drl") else ""
            cells.append(f"{statistics.mean(v.values()):.1f}{t}")
        team = config.rsplit("-", 2)[-2] + "-" + config.rsplit("-", 1)[-1]
        paper = PAPER.get(config, {}).get("drl:samples=10240", (None,))[0]
        drl = statistics.mean(m["drl:samples=1024"].values())
        target = (round(paper * TARGET_FACTOR[team], 1)
                  if paper and team in TARGET_FACTOR and config.startswith(TARGET_SIZES) else None)
        met = "-" if target is None else ("yes" if drl <= target else "no")
        gc = m.get("greedy-construct", {})
        common = [k for k in m["drl:samples=1024"] if k in gc]
        ratio = (f"{statistics.mean(m['drl:samples=1024'][k] for k in common) / statistics.mean(gc[k] for k in common):.2f}"
                 if common else "-")
        print(f"| {config.replace('-uniform-', ' ')} | {len(m['drl:samples=1024'])} | " + " | ".join(cells)
              + f" | {paper or '-'} | {target or '-'} | {met} | {ratio} |")
    for (config, method), n in sorted(failed.items()):
        print(f"\n{n} failed run(s): {config} {method}")


main()
