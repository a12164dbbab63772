"""Ratios of a vehicles-suite CSV: per team, DRL / bilevel-ts and DRL / greedy-construct over the
vehicle sets other than the paper's (ratio of the means per set, then the mean over sets), for each
DRL method in the file, with its mean seconds per instance.

    python3 bench/vehicle_ratios.py bench/results/vehicles_session6/results.csv [--size U45G15]
"""
from __future__ import annotations

import argparse
import csv
import statistics
from collections import defaultdict


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("--size", default="U45G15")
    args = ap.parse_args()
    runs = defaultdict(dict)  # (config, instance) -> method -> (minutes, seconds)
    for r in csv.DictReader(open(args.csv)):
        if r["status"] == "ok":
            runs[(r["config"], r["instance"])][r["method"]] = (float(r["mission_time_min"]), float(r["seconds"]))
    methods = sorted({m for v in runs.values() for m in v if m.startswith("drl")})
    for team in ("1-1", "2-1"):
        paper = f"{args.size}-uniform-{team}"
        for m in methods:
            per = defaultdict(lambda: {"drl": [], "bilevel": [], "greedy": [], "s": []})
            for (config, _), v in runs.items():
                if not (config.startswith(args.size) and config.endswith(team)) or config == paper:
                    continue
                if m in v and "bilevel-ts" in v and "greedy-construct" in v:
                    p = per[config]
                    p["drl"].append(v[m][0])
                    p["bilevel"].append(v["bilevel-ts"][0])
                    p["greedy"].append(v["greedy-construct"][0])
                    p["s"].append(v[m][1])
            if not per:
                continue
            mean = statistics.fmean
            to_bilevel = mean(mean(p["drl"]) / mean(p["bilevel"]) for p in per.values())
            to_greedy = mean(mean(p["drl"]) / mean(p["greedy"]) for p in per.values())
            seconds = mean(s for p in per.values() for s in p["s"])
            print(f"{args.size} {team} {m}: DRL / bilevel-ts {to_bilevel:.3f}, DRL / greedy-construct {to_greedy:.3f}, "
                  f"{seconds:.2f} s, {len(per)} vehicle sets")


if __name__ == "__main__":
    main()
