"""Print the README's table of the learned planner from bench/results/drl/<suite>/results.csv
(written by bench/run_drl_tables.sh): mean mission time (min) and median seconds per instance on
all N instances, then on the first M (where DRL(10240) and DRL(1024) without the local search ran,
all three on the same instances), the paper's DRL(10240) and issue 3's target for DRL(1024).

Usage: .venv/bin/python bench/drl_table.py [RESULTS_DIR]    (default bench/results/drl)
"""
import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from coroute_ros.bench.paper import PAPER  # noqa: E402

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


def _cell(m, seconds, key, only=None):
    v = m.get(key, {})
    if only is not None:
        v = {k: x for k, x in v.items() if k in only}
    if not v:
        return "-"
    t = f" ({statistics.median(seconds[key]):.2f} s)" if key.startswith("drl") else ""
    return f"{statistics.mean(v.values()):.1f}{t}"


def main():
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "bench/results/drl")
    minutes, seconds, failed = load(root)
    print("| config | N | greedy-construct | DRL greedy | DRL(1024) | target | met | DRL(1024) / greedy-construct "
          "| M | DRL(1024) on those M | DRL(1024) no polish | DRL(10240) | paper DRL(10240) |")
    print("|---" * 13 + "|")
    for config in sorted(minutes, key=lambda c: (int(c.split("G")[0][1:]), c)):
        m = minutes[config]
        if "drl:samples=1024" not in m:
            continue
        drl = m["drl:samples=1024"]
        team = config.rsplit("-", 2)[-2] + "-" + config.rsplit("-", 1)[-1]
        paper = PAPER.get(config, {}).get("drl:samples=10240", (None,))[0]
        target = (round(paper * TARGET_FACTOR[team], 1)
                  if paper and team in TARGET_FACTOR and config.startswith(TARGET_SIZES) else None)
        mean = statistics.mean(drl.values())
        met = "-" if target is None else ("yes" if mean <= target else "no")
        gc = m.get("greedy-construct", {})
        common = [k for k in drl if k in gc]
        ratio = (f"{statistics.mean(drl[k] for k in common) / statistics.mean(gc[k] for k in common):.2f}"
                 if common else "-")
        subset = set(m.get("drl:samples=10240", {})) | set(m.get("drl:samples=1024:polish=0", {}))
        sub = [_cell(m, seconds[config], k, subset) for k in
               ("drl:samples=1024", "drl:samples=1024:polish=0", "drl:samples=10240")] if subset else ["-"] * 3
        print(f"| {config.replace('-uniform-', ' ')} | {len(drl)} | {_cell(m, seconds[config], 'greedy-construct')} | "
              f"{_cell(m, seconds[config], 'drl-greedy')} | {_cell(m, seconds[config], 'drl:samples=1024')} | "
              f"{target or '-'} | {met} | {ratio} | {len(subset) or '-'} | " + " | ".join(sub) + f" | {paper or '-'} |")
    for (config, method), n in sorted(failed.items()):
        print(f"\n{n} failed run(s): {config} {method}")


main()
