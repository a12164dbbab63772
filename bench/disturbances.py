"""Whole missions in a disturbed world (coroute_ros/bench/disturbances.py): presets x battery
reserve x replans from what was measured (off: only when changes are queued, from the plan's
prediction; on: at every recharge event, from the fleet's report and the learned estimate).

    .venv/bin/python bench/disturbances.py --missions 20 --size 15,5,2,1 --method greedy-construct --out DIR

Writes DIR/disturbances.csv (one row a mission), DIR/summary.md (a row a cell) and
DIR/disturbances.png (UAVs lost and mission time against the reserve, with and without)."""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

import torch

from coroute_ros.bench.disturbances import mission_instance, planner, run_mission

PRESETS = ("none", "calm", "windy", "gusty")
RESERVES = (0.0, 0.05, 0.10, 0.15, 0.20)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=20)
    ap.add_argument("--size", default="15,5,2,1", help="aerial,ground,uavs,ugvs")
    ap.add_argument("--method", default="greedy-construct")
    ap.add_argument("--samples", type=int, default=128)
    ap.add_argument("--budget", type=float, default=1.0, help="seconds a replan may take")
    ap.add_argument("--presets", default=",".join(PRESETS))
    ap.add_argument("--reserves", default=",".join(str(r) for r in RESERVES))
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    size = tuple(int(x) for x in a.size.split(","))
    plan = planner(a.method, a.samples)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    reference = {}
    for seed in range(a.missions):  # the same missions undisturbed, with no reserve: the time they cost
        reference[seed] = run_mission(mission_instance(*size, 10000 + seed, 0.0), "none", seed, False, plan,
                                      a.budget).mission_s
    cells = [(p, float(r), m) for p in a.presets.split(",") for r in a.reserves.split(",") for m in (False, True)]
    for n, (preset, reserve, measured) in enumerate(cells, 1):
        for seed in range(a.missions):
            o = run_mission(mission_instance(*size, 10000 + seed, reserve), preset, seed, measured, plan, a.budget)
            rows.append({"preset": preset, "reserve": reserve, "measured": int(measured), "mission": seed,
                         "complete": int(o.complete), "uavs_lost": o.uavs_lost, "reserve_breaches": o.reserve_breaches,
                         "mission_min": round(o.mission_s / 60, 2), "undisturbed_min": round(reference[seed] / 60, 2),
                         "replans": o.replans, "failed_replans": o.failed_replans,
                         "worst_margin": round(o.worst_margin, 4),
                         "latency_p95_s": round(sorted(o.latencies_s)[int(0.95 * (len(o.latencies_s) - 1))], 4)
                         if o.latencies_s else 0.0})
        print(f"\r{n}/{len(cells)} cells", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    with open(out / "disturbances.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = [f"U{size[0]}G{size[1]} {size[2]}-{size[3]}, {a.method}, {a.missions} missions a cell", "",
             "| preset | reserve | measured | complete | missions losing a UAV | UAVs lost | reserve breaches "
             "| time vs undisturbed (complete) | replans | worst landing margin |", "|---|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for preset, reserve, measured in cells:
        cell = [r for r in rows if (r["preset"], r["reserve"], r["measured"]) == (preset, reserve, int(measured))]
        done = [r for r in cell if r["complete"] and not r["uavs_lost"]]
        cost = statistics.mean(r["mission_min"] / r["undisturbed_min"] - 1 for r in done) if done else float("nan")
        s = {"complete": sum(r["complete"] for r in cell), "losing": sum(1 for r in cell if r["uavs_lost"]),
             "lost": sum(r["uavs_lost"] for r in cell), "breaches": sum(r["reserve_breaches"] for r in cell),
             "cost": cost, "replans": statistics.mean(r["replans"] for r in cell),
             "worst": min(r["worst_margin"] for r in cell)}
        summary[(preset, reserve, measured)] = s
        lines.append(f"| {preset} | {reserve:.0%} | {'on' if measured else 'off'} | {s['complete']}/{len(cell)} | "
                     f"{s['losing']} | {s['lost']} | {s['breaches']} | {cost:+.1%} | {s['replans']:.1f} | "
                     f"{s['worst']:.3f} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    _plot(summary, a, out / "disturbances.png")


def _plot(summary, a, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for preset in a.presets.split(","):
        for measured, style in ((False, "--"), (True, "-")):
            rs = [float(r) for r in a.reserves.split(",")]
            cells = [summary[(preset, r, measured)] for r in rs]
            label = f"{preset}, {'measured' if measured else 'predicted'}"
            ax1.plot([100 * r for r in rs], [c["losing"] / a.missions for c in cells], style, marker="o", label=label)
            ax2.plot([100 * r for r in rs], [100 * c["cost"] for c in cells], style, marker="o", label=label)
    ax1.set(xlabel="battery reserve (%)", ylabel="share of missions losing a UAV", title="UAVs lost")
    ax2.set(xlabel="battery reserve (%)", ylabel="mission time vs undisturbed (%)", title="time safety costs")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
