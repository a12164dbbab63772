"""The vehicle-set report of a bench CSV (`coroute bench --suite vehicles`): per vehicle set and
configuration, the mean mission times and the ratios DRL / bilevel-ts and DRL / greedy-construct
(of the means, as the issue's tables), and a box plot of the per-instance DRL / bilevel-ts ratios."""
from __future__ import annotations

import statistics
from collections import defaultdict
from pathlib import Path

from ..problem.vehicle_sets import VEHICLE_SETS
from .runner import OK
from .summary import append_section, save_figure

GREEDY, BILEVEL = "greedy-construct", "bilevel-ts"


def vehicle_set_of(group: str) -> str:
    """The vehicle set a configuration group names (suites.Config.group ends with it), else 'paper'."""
    for name in sorted(VEHICLE_SETS, key=len, reverse=True):
        if name != "paper" and group.endswith("-" + name):
            return name
    return "paper"


def _pick(labels, prefix: str) -> str | None:
    return next((m for m in sorted(labels) if m == prefix or m.startswith(prefix + ":")), None)


def table(rows) -> list:
    """One dict per (vehicle set, configuration): means, ratios, per-instance ratios, failures."""
    times = defaultdict(dict)  # (vehicles, config) -> {(method, instance): minutes}
    failed = defaultdict(int)
    for r in rows:
        key = (vehicle_set_of(r["group"]), r["config"])
        if r["status"] != OK:
            failed[key] += 1
            continue
        times[key][(r["method"], int(r["instance"]))] = float(r["mission_time_min"])
    out = []
    for (veh, config), t in times.items():
        labels = {m for m, _ in t}
        drl, bil, gre = _pick(labels, "drl"), _pick(labels, BILEVEL), _pick(labels, GREEDY)
        if drl is None:
            continue
        # only instances every method solved, so each ratio compares the same missions
        common = sorted({k for m, k in t if m == drl and all((x, k) in t for x in (bil, gre) if x)})
        if not common:
            continue
        mean = {m: statistics.fmean(t[(m, k)] for k in common) for m in (drl, bil, gre) if m}
        row = {"vehicles": veh, "config": config, "n": len(common), "failed": failed[(veh, config)],
               "drl": mean[drl], "bilevel": mean.get(bil), "greedy": mean.get(gre),
               "drl_label": drl, "per_instance": [t[(drl, k)] / t[(bil, k)] for k in common] if bil else []}
        row["vs_bilevel"] = mean[drl] / mean[bil] if bil else None
        row["vs_greedy"] = mean[drl] / mean[gre] if gre else None
        out.append(row)
    order = list(VEHICLE_SETS)
    return sorted(out, key=lambda r: (order.index(r["vehicles"]), r["config"]))


def _size_team(config: str) -> str:
    """'U45G15-uniform-battery-0.7x-2-1' -> 'U45G15 2-1'."""
    parts = config.split("-")
    return f"{parts[0]} {parts[-2]}-{parts[-1]}"


def _f(x, nd=1):
    return "-" if x is None else f"{x:.{nd}f}"


def markdown(rows: list) -> str:
    lines = ["## DRL under other vehicles", "",
             "Mean mission time (min) over the instances every method solved; ratios of the means.", "",
             "| vehicles | config | N | greedy-construct | bilevel-ts | DRL | DRL / bilevel-ts | DRL / "
             "greedy-construct |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        note = f" ({r['failed']} failed)" if r["failed"] else ""
        lines.append(f"| {r['vehicles']} | {r['config']}{note} | {r['n']} | {_f(r['greedy'])} | {_f(r['bilevel'])} "
                     f"| {_f(r['drl'])} | {_f(r['vs_bilevel'], 3)} | {_f(r['vs_greedy'], 3)} |")
    lines += ["", "Means of the ratios per size and team:", "",
              "| size, team | vehicle sets | DRL / bilevel-ts | DRL / greedy-construct |", "|---|---|---|---|"]
    for key in sorted({_size_team(r["config"]) for r in rows}):
        for label, keep in (("the paper's", lambda v: v == "paper"), ("the others", lambda v: v != "paper")):
            sel = [r for r in rows if keep(r["vehicles"]) and _size_team(r["config"]) == key and r["vs_bilevel"]]
            if sel:
                lines.append(f"| {key} | {label} ({len(sel)}) | {statistics.fmean(r['vs_bilevel'] for r in sel):.3f} "
                             f"| {statistics.fmean(r['vs_greedy'] for r in sel):.3f} |")
    return "\n".join(lines) + "\n"


def plot(rows: list, path) -> Path | None:
    """Box plot of per-instance DRL / bilevel-ts ratios, one box per vehicle set (all its configurations)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = defaultdict(list)
    for r in rows:
        by[r["vehicles"]] += r["per_instance"]
    names = [v for v in VEHICLE_SETS if by.get(v)]
    if not names:
        return None
    fig, ax = plt.subplots(figsize=(1.1 * len(names) + 2, 4))
    ax.boxplot([by[v] for v in names], showfliers=True)
    ax.set_xticks(range(1, len(names) + 1), names, rotation=30, ha="right", fontsize=8)
    ax.axhline(1.0, color="grey", lw=0.8, ls="--")
    ax.set_ylabel("DRL / bilevel-ts (per instance)")
    ax.set_title("DRL against bilevel-ts under each vehicle set", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    return save_figure(fig, path)


def append_to_report(out_dir, rows) -> str:
    """Add the vehicle table (and plots/vehicles.png) to OUT/summary.md when the CSV holds more than
    one vehicle set; returns the text added ('' otherwise)."""
    if len({vehicle_set_of(r["group"]) for r in rows}) < 2:
        return ""
    t = table(rows)
    if not t:
        return ""
    return append_section(out_dir, markdown(t), plot(t, Path(out_dir) / "plots" / "vehicles.png"))
