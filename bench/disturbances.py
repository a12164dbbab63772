"""Whole missions in a disturbed world through the planner's coordinator and the simulated fleet
(coroute_ros/bench/disturbances.py): presets x battery reserve x the watch (off: the planner of
old, replanning only for queued changes, from the plan's prediction; on: the watch, the learned
vehicles and replans from the fleet's report), and today's planner (reserve 0, watch off) as a row.

    .venv/bin/python bench/disturbances.py --missions 20 --size 15,5,2,1 --method drl --out DIR

Writes DIR/disturbances.csv (one row a mission), DIR/summary.md (a row a cell) and
DIR/disturbances.png (missions losing a UAV and mission time against the reserve)."""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

import torch

from coroute_ros.bench.disturbances import mission_instance, run_mission
from coroute_ros.mission.coordinator import PlannerSettings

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
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    missions = [mission_instance(*size, 10000 + seed) for seed in range(a.missions)]

    def settings(reserve, watch):
        off = {} if watch else {"energy_margin": 0.0}  # the planner of old: no margin either
        return PlannerSettings(method=a.method, samples=a.samples, replan_time_budget=a.budget,
                               battery_reserve=reserve, watch=watch, learn_world=watch, **off)

    # the same missions undisturbed, planned by today's planner (no reserve, no watch): the time they take
    reference = {seed: run_mission(*missions[seed], "none", seed, settings(0.0, False)).mission_s
                 for seed in range(a.missions)}
    cells = [(p, float(r), w) for p in a.presets.split(",") for r in a.reserves.split(",") for w in (False, True)]
    for n, (preset, reserve, watch) in enumerate(cells, 1):
        for seed in range(a.missions):
            o = run_mission(*missions[seed], preset, seed, settings(reserve, watch))
            rows.append({"preset": preset, "reserve": reserve, "watch": int(watch), "mission": seed,
                         "complete": int(o.complete), "uavs_lost": o.uavs_lost, "reserve_breaches": o.reserve_breaches,
                         "mission_min": round(o.mission_s / 60, 2), "undisturbed_min": round(reference[seed] / 60, 2),
                         "replans": o.replans, "watch_replans": o.watch_replans, "failed_replans": o.failed_replans,
                         "worst_margin": round(o.worst_margin, 4),
                         "latency_p95_s": round(sorted(o.latencies_s)[int(0.95 * (len(o.latencies_s) - 1))], 4)
                         if o.latencies_s else 0.0})
        print(f"\r{n}/{len(cells)} cells", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    with open(out / "disturbances.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = [f"U{size[0]}G{size[1]} {size[2]}-{size[3]}, {a.method} ({a.samples} samples, {a.budget} s a replan), "
             f"{a.missions} missions a cell; time against the same missions undisturbed with no reserve", "",
             "| preset | reserve | watch | complete | missions losing a UAV | UAVs lost | reserve breaches "
             "| time vs undisturbed (complete) | replans | of them the watch's | replan p95 (s) | worst landing margin |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for preset, reserve, watch in cells:
        cell = [r for r in rows if (r["preset"], r["reserve"], r["watch"]) == (preset, reserve, int(watch))]
        done = [r for r in cell if r["complete"] and not r["uavs_lost"]]
        cost = statistics.mean(r["mission_min"] / r["undisturbed_min"] - 1 for r in done) if done else float("nan")
        s = {"complete": sum(r["complete"] for r in cell), "losing": sum(1 for r in cell if r["uavs_lost"]),
             "lost": sum(r["uavs_lost"] for r in cell), "breaches": sum(r["reserve_breaches"] for r in cell),
             "cost": cost, "replans": statistics.mean(r["replans"] for r in cell),
             "watch": statistics.mean(r["watch_replans"] for r in cell),
             "p95": max(r["latency_p95_s"] for r in cell),
             "worst": min(r["worst_margin"] for r in cell)}
        summary[(preset, reserve, watch)] = s
        lines.append(f"| {preset} | {reserve:.0%} | {'on' if watch else 'off'} | {s['complete']}/{len(cell)} | "
                     f"{s['losing']} | {s['lost']} | {s['breaches']} | {cost:+.1%} | {s['replans']:.1f} | "
                     f"{s['watch']:.1f} | {s['p95']:.2f} | {s['worst']:.3f} |")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    _plot(summary, a, out / "disturbances.png")


def _plot(summary, a, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for preset in a.presets.split(","):
        for watch, style in ((False, "--"), (True, "-")):
            rs = [float(r) for r in a.reserves.split(",")]
            cells = [summary[(preset, r, watch)] for r in rs]
            label = f"{preset}, watch {'on' if watch else 'off'}"
            ax1.plot([100 * r for r in rs], [c["losing"] / a.missions for c in cells], style, marker="o", label=label)
            ax2.plot([100 * r for r in rs], [100 * c["cost"] for c in cells], style, marker="o", label=label)
    ax1.set(xlabel="battery reserve (%)", ylabel="share of missions losing a UAV", title="UAVs lost")
    ax2.set(xlabel="battery reserve (%)", ylabel="mission time vs undisturbed (%)", title="time safety costs")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
