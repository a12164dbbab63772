"""Print the README's compact results table from bench/results/table1 and table2 CSVs.

Usage: .venv/bin/python bench/readme_table.py     (after the `coroute bench` runs in docs/RESULTS.md)
"""
import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from coroute_ros.bench.paper import PAPER  # noqa: E402

COLUMNS = [("greedy-construct", "greedy-construct"), ("bilevel (best of GLS/TS/SA, 10 s)", "bilevel"),
           ("DRL greedy", "drl-greedy"), ("DRL(1024)", "drl:samples=1024"), ("DRL(10240)", "drl:samples=10240")]


def main():
    cells = defaultdict(lambda: defaultdict(list))  # config -> method -> [minutes]
    secs = defaultdict(lambda: defaultdict(list))
    for suite in ("table1", "table2"):
        path = Path("bench/results") / suite / "results.csv"
        if not path.exists():
            continue
        for row in csv.DictReader(path.open()):
            if row["status"] != "ok":
                continue
            method = row["method"]
            if method.startswith("bilevel-") and ":" not in method:
                method = "bilevel:" + method
            cells[row["config"]][method].append(float(row["mission_time_min"]))
            secs[row["config"]][method].append(float(row["seconds"]))
    print("| config | N | " + " | ".join(c for c, _ in COLUMNS) + " | paper DRL(10240) | paper best heuristic |")
    print("|---" * (len(COLUMNS) + 4) + "|")
    for config in sorted(cells, key=lambda c: (int(c.split("G")[0][1:]), c)):
        m = cells[config]
        if "drl:samples=1024" not in m:
            continue
        out = []
        for _, key in COLUMNS:
            if key == "bilevel":
                means = [statistics.mean(v) for k, v in m.items() if k.startswith("bilevel:")]
                out.append(f"{min(means):.1f}" if means else "-")
            elif key in m:
                med = statistics.median(secs[config][key])
                out.append(f"{statistics.mean(m[key]):.1f} ({med:.2f} s)" if key.startswith("drl") else
                           f"{statistics.mean(m[key]):.1f}")
            else:
                out.append("-")
        paper = PAPER.get(config, {})
        p_drl = paper.get("drl:samples=10240", (None,))[0] if paper else None
        heur = [v[0] for k, v in paper.items() if k.startswith("bilevel")]
        n = len(m["drl:samples=1024"])
        label = config.replace("-uniform-", " ")
        print(f"| {label} | {n} | " + " | ".join(out) +
              f" | {p_drl if p_drl else '-'} | {min(heur) if heur else '-'} |")


main()
