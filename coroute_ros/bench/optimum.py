"""Optimality gaps of a bench CSV against a proven reference: per instance, gap % of a method =
(its mission time - reference) / reference, where the reference is the `exact` optimum (1-1 teams)
or else the `lower-bound` method's bound (then the gap is an upper bound on the true gap)."""
from __future__ import annotations

import math
import statistics
from collections import defaultdict
from pathlib import Path

from .runner import OK
from .summary import append_section, save_figure

REFERENCES = ("exact", "lower-bound")
AT_OPTIMUM_PCT = 0.01


def _reference(rows) -> dict:
    """(config, instance) -> (reference minutes, which)."""
    out = {}
    for which in REFERENCES:
        for r in rows:
            key = (r["config"], int(r["instance"]))
            if r["method"] == which and r["status"] == OK and r.get("bound_min") and key not in out:
                out[key] = (float(r["bound_min"]), "optimum" if which == "exact" else "lower bound")
    return out


def gaps(rows) -> dict:
    """config -> {"reference": 'optimum' | 'lower bound', "n": instances, "methods": {label: stats}}."""
    ref = _reference(rows)
    per = defaultdict(lambda: defaultdict(list))
    secs = defaultdict(lambda: defaultdict(list))
    kinds = defaultdict(set)
    failed = defaultdict(lambda: defaultdict(int))
    for r in rows:
        key = (r["config"], int(r["instance"]))
        if key not in ref or r["method"] in REFERENCES and ref[key][1] == "optimum" and r["method"] != "exact":
            continue
        if r["status"] != OK:
            failed[r["config"]][r["method"]] += 1
            continue
        value, kind = ref[key]
        kinds[r["config"]].add(kind)
        per[r["config"]][r["method"]].append((float(r["mission_time_min"]) - value) / value * 100.0)
        if r["seconds"] not in ("", None):
            secs[r["config"]][r["method"]].append(float(r["seconds"]))
    out = {}
    for config, methods in per.items():
        stats = {}
        for m, g in methods.items():
            stats[m] = {"n": len(g), "mean": statistics.fmean(g), "median": statistics.median(g), "max": max(g),
                        "at_ref": 100.0 * sum(v <= AT_OPTIMUM_PCT for v in g) / len(g),
                        "time": statistics.fmean(secs[config][m]) if secs[config][m] else math.nan,
                        "failed": failed[config][m], "values": g}
        out[config] = {"reference": " / ".join(sorted(kinds[config])),
                       "n": max(s["n"] for s in stats.values()), "methods": stats}
    return out


def markdown(table: dict, title: str = "Optimality gap") -> str:
    lines = [f"## {title}", "",
             "Gap % = (mission time - reference) / reference per instance. Reference *optimum*: the `exact` "
             "method's proven optimum; *lower bound*: the `lower-bound` method's proven bound, so the gap shown "
             "is at least the true gap.", "",
             "| config | reference | method | N | mean gap % | median gap % | max gap % | at reference % | s / "
             "instance |",
             "|---|---|---|---|---|---|---|---|---|"]
    for config in sorted(table):
        t = table[config]
        for m, s in t["methods"].items():
            note = f" ({s['failed']} failed)" if s["failed"] else ""
            mean, median, top = (round(s[k], 2) + 0.0 for k in ("mean", "median", "max"))  # no "-0.00"
            lines.append(f"| {config} | {t['reference']} | {m}{note} | {s['n']} | {mean:.2f} | {median:.2f} "
                         f"| {top:.2f} | {s['at_ref']:.0f} | {s['time']:.3f} |")
    return "\n".join(lines) + "\n"


def _short(label: str) -> str:
    """'drl:samples=1024' -> 'drl(1024)', 'bilevel-ts:time_limit=3' -> 'bilevel-ts 3 s'."""
    name, *opts = label.split(":")
    for o in opts:
        key, _, value = o.partition("=")
        name += f"({value})" if key == "samples" else f" {value} s" if key == "time_limit" else f" {o}"
    return name


def plot(table: dict, path) -> Path | None:
    """One box plot of gaps per configuration (the references themselves left out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    configs = sorted(table)
    if not configs:
        return None
    cols = min(4, len(configs))
    rows = -(-len(configs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.6 * rows), squeeze=False)
    for ax in axes.flat[len(configs):]:
        ax.set_visible(False)
    for ax, config in zip(axes.flat, configs):
        ms = {m: s for m, s in table[config]["methods"].items() if m not in REFERENCES}
        ax.boxplot([s["values"] for s in ms.values()], showfliers=True)
        ax.set_xticks(range(1, len(ms) + 1), [_short(m) for m in ms], rotation=45, fontsize=7)
        ax.set_title(f"{config}\nvs {table[config]['reference']}", fontsize=8)
        ax.set_ylabel("gap %")
        ax.grid(axis="y", alpha=0.3)
    return save_figure(fig, path)


def append_to_report(out_dir, rows) -> str:
    """Add the gap table (and plots/optimality_gap.png) to OUT/summary.md when the CSV has a
    reference method; returns the text added ('' when there is none)."""
    if not any(r["method"] in REFERENCES for r in rows):
        return ""
    table = gaps(rows)
    if not table:
        return ""
    return append_section(out_dir, markdown(table), plot(table, Path(out_dir) / "plots" / "optimality_gap.png"))
