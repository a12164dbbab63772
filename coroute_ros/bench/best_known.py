"""A method's distance to the best known plan, per instance: the best known is the best of the
reference methods in a bench CSV (by default DRL(10240) with 20 s of polish and bilevel-ts with
60 s) and of the method itself. `coroute bench --report DIR` adds the table (and plots/gaps.png) to
DIR/summary.md when the CSV holds a reference method."""
from __future__ import annotations

import statistics
from collections import defaultdict
from pathlib import Path

from .runner import OK
from .summary import append_section, save_figure

REFERENCES = ("drl:samples=10240:polish=20", "bilevel-ts:time_limit=60")
METHOD = "drl:samples=1024"


def gaps(rows, method: str = METHOD, refs=REFERENCES) -> dict:
    """config -> per-instance % of `method` above the best of `refs` and itself, in instance order."""
    times = defaultdict(dict)
    for r in rows:
        if r["status"] == OK:
            times[(r["config"], int(r["instance"]))][r["method"]] = float(r["mission_time_min"])
    out = defaultdict(list)
    for (config, _k), t in sorted(times.items()):
        if method not in t or not any(m in t for m in refs):
            continue
        best = min([t[m] for m in refs if m in t] + [t[method]])
        out[config].append((t[method] - best) / best * 100.0)
    return dict(out)


def table(rows, method: str = METHOD, refs=REFERENCES) -> list:
    """One dict per configuration: instances, mean and max % above the best known, share at it."""
    out = []
    for config, g in gaps(rows, method, refs).items():
        out.append({"config": config, "n": len(g), "mean": statistics.fmean(g), "max": max(g),
                    "at_best": 100.0 * sum(x <= 0.01 for x in g) / len(g)})
    return out


def markdown(t: list, method: str = METHOD) -> str:
    lines = [f"## {method} against the best known plan", "",
             "| config | instances | mean % above the best known | max % | at the best known % |",
             "|---|---|---|---|---|"]
    lines += [f"| {r['config']} | {r['n']} | {r['mean']:.2f} | {r['max']:.2f} | {r['at_best']:.0f} |" for r in t]
    return "\n".join(lines) + "\n"


def plot(g: dict, path) -> Path | None:
    """Each configuration's per-instance gaps, sorted."""
    if not g:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(g), figsize=(5.5 * len(g), 3.8), squeeze=False)
    for ax, (config, v) in zip(axes[0], g.items()):
        v = sorted(v, reverse=True)
        ax.plot(range(1, len(v) + 1), v, "o-", color="C0", label=f"mean {statistics.fmean(v):.2f} %")
        ax.set_title(config)
        ax.set_xlabel("instances, sorted by gap")
        ax.set_ylabel("% above the best known")
        ax.legend(fontsize=8)
    return save_figure(fig, path)


def append_to_report(out_dir, rows) -> str:
    """Append the table (and plots/gaps.png) to OUT/summary.md when the rows hold a reference method
    beside METHOD; returns the text added ('' when there is none)."""
    labels = {r["method"] for r in rows}
    if METHOD not in labels or not labels & set(REFERENCES):
        return ""
    return append_section(out_dir, markdown(table(rows)), plot(gaps(rows), Path(out_dir) / "plots" / "gaps.png"))
