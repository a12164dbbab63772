"""DRL(1024)'s distance to the best known plan per instance (issue 13 target): the best known is the
best of the reference methods of a bench CSV (by default DRL(10240) with 20 s of polish and
bilevel-ts with 60 s, and DRL(1024) itself).

    python bench/best_known_gap.py bench/results/best_known/results.csv
"""
from __future__ import annotations

import argparse
import csv
import statistics
from collections import defaultdict

REFERENCES = ("drl:samples=10240:polish=20", "bilevel-ts:time_limit=60")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("--method", default="drl:samples=1024")
    ap.add_argument("--references", default=",".join(REFERENCES))
    args = ap.parse_args()
    refs = args.references.split(",")
    times = defaultdict(dict)
    for r in csv.DictReader(open(args.csv)):
        if r["status"] == "ok":
            times[(r["config"], int(r["instance"]))][r["method"]] = float(r["mission_time_min"])
    per_config = defaultdict(list)
    for (config, k), t in sorted(times.items()):
        if args.method not in t or not any(m in t for m in refs):
            continue
        best = min([t[m] for m in refs if m in t] + [t[args.method]])
        per_config[config].append((t[args.method] - best) / best * 100.0)
    print("| config | instances | mean % above best known | max % | at best known % |")
    print("|---|---|---|---|---|")
    for config, gaps in per_config.items():
        at = 100.0 * sum(g <= 0.01 for g in gaps) / len(gaps)
        print(f"| {config} | {len(gaps)} | {statistics.fmean(gaps):.2f} | {max(gaps):.2f} | {at:.0f} |")


if __name__ == "__main__":
    main()
