"""`coroute bench --suite pareto`: mission time against the time the user gives.

Every method of PARETO_METHODS plans every instance once per budget of PARETO_BUDGETS (bench/suites.py); per
configuration, the mean mission time at each budget (and, where the `exact` optimum is known, the
mean gap to it) is a table and a plot (OUT/plots/pareto-<config>.png). construct-search is the
learned planner's searches started from greedy-construct's plan with no policy, so the policy's own
share is the distance between it and drl.
"""
from __future__ import annotations

import statistics
from collections import defaultdict
from pathlib import Path

from .runner import CSV_NAME, OK, read_rows
from .suites import PARETO_METHODS
from .summary import save_figure

REFERENCE = "exact"
REFERENCE_MAX_TASKS = 10  # the configurations the optimum is proven for


def _split(label: str):
    """'drl:time_limit=0.5' -> ('drl', 0.5); labels without a budget -> (label, None)."""
    name, *opts = label.split(":")
    for o in opts:
        if o.startswith("time_limit="):
            return name, float(o.split("=", 1)[1])
    return name, None


def curves(rows) -> dict:
    """config -> {"reference": bool, "methods": {method: {budget: {"mean", "gap", "seconds", "n", "failed"}}}}."""
    optimum = {(r["config"], int(r["instance"])): float(r["mission_time_min"]) for r in rows
               if r["method"] == REFERENCE and r["status"] == OK}
    cells = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    failed = defaultdict(int)
    for r in rows:
        name, budget = _split(r["method"])
        if budget is None:
            continue
        if r["status"] != OK:
            failed[(r["config"], name, budget)] += 1
            continue
        cells[r["config"]][name][budget].append((int(r["instance"]), float(r["mission_time_min"]),
                                                 float(r["seconds"] or "nan")))
    out = {}
    for config, methods in cells.items():
        has_ref = any(key[0] == config for key in optimum)
        table = {}
        for name, budgets in methods.items():
            table[name] = {}
            for b, vals in sorted(budgets.items()):
                gaps = [(t - optimum[(config, k)]) / optimum[(config, k)] * 100.0 for k, t, _ in vals
                        if (config, k) in optimum]
                table[name][b] = {"mean": statistics.fmean(t for _, t, _ in vals),
                                  "by_instance": {k: t for k, t, _ in vals},
                                  "gap": statistics.fmean(gaps) if has_ref and gaps else None,
                                  "worst_gap": max(gaps) if has_ref and gaps else None,
                                  "seconds": statistics.fmean(s for _, _, s in vals), "n": len(vals),
                                  "failed": failed[(config, name, b)]}
        out[config] = {"reference": has_ref, "methods": table}
    return out


def _ordered(methods: dict) -> list:
    return [m for m in PARETO_METHODS if m in methods] + sorted(m for m in methods if m not in PARETO_METHODS)


def markdown(table: dict) -> str:
    lines = ["## Mission time against the time budget", "",
             "Mean mission time (min) of each method given `time_limit` seconds (columns); where the optimum is "
             "proven (`exact`), the mean and worst gap to it (%) too. Mean seconds taken in the last row of each "
             "method's cell.", ""]
    for config in sorted(table):
        t = table[config]
        budgets = sorted({b for m in t["methods"].values() for b in m})
        lines += [f"### {config}", "", "| method | " + " | ".join(f"{b:g} s" for b in budgets) + " |",
                  "|---|" + "---|" * len(budgets)]
        for name in _ordered(t["methods"]):
            cells = []
            for b in budgets:
                c = t["methods"][name].get(b)
                if c is None:
                    cells.append("")
                    continue
                text = f"{c['mean']:.1f}"
                if c["gap"] is not None:
                    text += f" ({c['gap']:.2f} %, worst {c['worst_gap']:.1f} %)"
                text += f"<br>{c['seconds']:.2f} s" + (f", {c['failed']} failed" if c["failed"] else "")
                cells.append(text)
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def inversions(table: dict, method: str = "drl") -> list:
    """(config, smaller budget, larger budget) where `method`'s mean got worse with more time."""
    out = []
    for config, t in table.items():
        pts = sorted(t["methods"].get(method, {}).items())
        for (b0, c0), (b1, c1) in zip(pts, pts[1:]):
            if c1["mean"] > c0["mean"] + 1e-6:
                out.append((config, b0, b1))
    return out


def plots(table: dict, out_dir) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for config, t in sorted(table.items()):
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        for name in _ordered(t["methods"]):
            pts = sorted(t["methods"][name].items())
            ys = [c["gap"] if t["reference"] else c["mean"] for _, c in pts]
            ax.plot([b for b, _ in pts], ys, marker="o", label=name)
        ax.set_xscale("log", base=2)
        budgets = sorted({b for m in t["methods"].values() for b in m})
        ax.set_xticks(budgets, [f"{b:g}" for b in budgets])
        ax.minorticks_off()
        ax.set_xlabel("time budget (s)")
        ax.set_ylabel("mean gap to the optimum (%)" if t["reference"] else "mean mission time (min)")
        ax.set_title(f"{config}: mission time against the budget")
        ax.grid(True, alpha=0.3)
        ax.legend()
        paths.append(save_figure(fig, Path(out_dir) / "plots" / f"pareto-{config}.png"))
    return paths


def write(out_dir, table: dict | None = None) -> str:
    """OUT/summary.md (the tables) and OUT/plots/pareto-*.png from `table` (default: the curves of
    OUT/results.csv); returns the text."""
    out = Path(out_dir)
    table = curves(read_rows(out / CSV_NAME)) if table is None else table
    text = markdown(table)
    bad = inversions(table)
    text += "\n" + ("drl's mean mission time never grows with the budget here." if not bad else
                    "drl's mean mission time grew with the budget at: " +
                    ", ".join(f"{c} {a:g} -> {b:g} s" for c, a, b in bad) + ".") + "\n"
    pngs = plots(table, out)
    text += "\n" + "\n".join(f"![{p.stem}](plots/{p.name})" for p in pngs) + "\n"
    (out / "summary.md").write_text(text)
    return text


def reference_configs(configs) -> list:
    return [c for c in configs if c.aerial + c.ground <= REFERENCE_MAX_TASKS]


def _ratio(mine: dict, other: dict) -> float | None:
    """Mean of `mine` over the mean of `other` on the instances both planned (None: none in common)."""
    common = sorted(set(mine) & set(other))
    if not common:
        return None
    return statistics.fmean(mine[k] for k in common) / statistics.fmean(other[k] for k in common)


def headline(table: dict, budget: float = 1.0) -> str:
    """At `budget` s, per configuration: drl's mean mission time over the best other method's (on the
    instances both planned), its gap to the optimum, and at how many budgets drl's mean is the lowest."""
    parts = []
    for config in sorted(table):
        methods = table[config]["methods"]
        drl = methods.get("drl", {})
        if budget not in drl:
            continue
        text = config
        ratios = {m: _ratio(drl[budget]["by_instance"], c[budget]["by_instance"]) for m, c in methods.items()
                  if m != "drl" and budget in c}
        ratios = {m: r for m, r in ratios.items() if r is not None}
        if ratios:
            best = max(ratios, key=ratios.get)  # the other method closest to drl (or ahead of it)
            text += f": drl {ratios[best]:.3f} of {best} at {budget:g} s"
        if drl[budget]["gap"] is not None:
            text += f", {drl[budget]['gap']:.2f} % from the optimum"
        contested = [b for b in sorted(drl) if any(b in c for m, c in methods.items() if m != "drl")]
        wins = [b for b in contested
                if all((_ratio(drl[b]["by_instance"], c[b]["by_instance"]) or 0.0) < 1.0 + 1e-9
                       for m, c in methods.items() if m != "drl" and b in c)]
        text += f"; lowest of all at {len(wins)} of {len(contested)} budgets"
        parts.append(text)
    return "; ".join(parts) if parts else "no runs yet"
