"""DRL(1024)'s distance to the best known plan per instance (issue 13 target): the best known is the
best of the reference methods of a bench CSV (by default DRL(10240) with 20 s of polish and
bilevel-ts with 60 s, and DRL(1024) itself).

    python bench/best_known_gap.py bench/results/best_known/results.csv [--png gaps.png [--before OLD.csv]]

--png draws each configuration's per-instance gaps, sorted; --before adds another run's DRL(1024) gaps
to the same references (e.g. an earlier session's CSV) for comparison.
"""
from __future__ import annotations

import argparse
import csv
import statistics
from collections import defaultdict

REFERENCES = ("drl:samples=10240:polish=20", "bilevel-ts:time_limit=60")


def gaps_of(path: str, method: str, refs: list) -> dict:
    """config -> per-instance % of `method` above the best of `refs` and itself, instance order."""
    times = defaultdict(dict)
    for r in csv.DictReader(open(path)):
        if r["status"] == "ok":
            times[(r["config"], int(r["instance"]))][r["method"]] = float(r["mission_time_min"])
    per_config = defaultdict(list)
    for (config, k), t in sorted(times.items()):
        if method not in t or not any(m in t for m in refs):
            continue
        best = min([t[m] for m in refs if m in t] + [t[method]])
        per_config[config].append((t[method] - best) / best * 100.0)
    return per_config


def plot(gaps: dict, before: dict | None, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(gaps), figsize=(5.5 * len(gaps), 3.8), squeeze=False)
    for ax, (config, g) in zip(axes[0], gaps.items()):
        if before and config in before:
            b = sorted(before[config], reverse=True)
            ax.plot(range(1, len(b) + 1), b, "o--", color="0.6", label=f"before: mean {statistics.fmean(b):.2f} %")
        g = sorted(g, reverse=True)
        ax.plot(range(1, len(g) + 1), g, "o-", color="C0", label=f"now: mean {statistics.fmean(g):.2f} %")
        ax.axhline(0.5, color="C3", lw=0.8, ls=":", label="target mean 0.5 %")
        ax.set_title(config)
        ax.set_xlabel("instances, sorted by gap")
        ax.set_ylabel("% above the best known")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("--method", default="drl:samples=1024")
    ap.add_argument("--references", default=",".join(REFERENCES))
    ap.add_argument("--png", default=None, help="draw the per-instance gaps here")
    ap.add_argument("--before", default=None, help="with --png: another run's CSV, drawn beside")
    args = ap.parse_args()
    refs = args.references.split(",")
    per_config = gaps_of(args.csv, args.method, refs)
    print("| config | instances | mean % above best known | max % | at best known % |")
    print("|---|---|---|---|---|")
    for config, gaps in per_config.items():
        at = 100.0 * sum(g <= 0.01 for g in gaps) / len(gaps)
        print(f"| {config} | {len(gaps)} | {statistics.fmean(gaps):.2f} | {max(gaps):.2f} | {at:.0f} |")
    if args.png:
        plot(per_config, gaps_of(args.before, args.method, refs) if args.before else None, args.png)


if __name__ == "__main__":
    main()
