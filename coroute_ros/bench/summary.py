"""Paper-style summary of a bench CSV: objective mean ± sd (min), gap % to the best method, time
per instance, win rate, failures; box plots per method. `coroute bench --report DIR` regenerates
DIR/summary.md and DIR/plots/*.png from DIR/results.csv alone."""
from __future__ import annotations

import math
import statistics
from collections import defaultdict
from pathlib import Path

from ..problem.errors import InputError
from .paper import PAPER
from .runner import CSV_NAME, OK, read_rows

TEAM_ORDER = ["1-1", "2-1", "2-2", "4-2", "5-3", "6-4"]
WIN_TOL_MIN = 1e-3
PAPER_LABELS = {"drl-greedy": "DRL (greedy)", "drl-mf-greedy": "DRL MF (greedy)", "drl:samples=1024": "DRL (1024)",
                "drl-mf:samples=1024": "DRL MF (1024)", "drl:samples=10240": "DRL (10240)",
                "drl-mf:samples=10240": "DRL MF (10240)", "bilevel-gls": "GLS", "bilevel-ts": "TS",
                "bilevel-sa": "SA"}


def _team_key(t):
    return (TEAM_ORDER.index(t) if t in TEAM_ORDER else len(TEAM_ORDER), t)


def compute(rows) -> dict:
    """config -> {"group", "team", "n", "methods": {label: stats}} (stats: mean, sd, min, time,
    gap, win, ok, failed, fail_examples)."""
    by_config = defaultdict(list)
    for r in rows:
        by_config[r["config"]].append(r)
    out = {}
    for config, rs in by_config.items():
        methods = list(dict.fromkeys(r["method"] for r in rs))
        instances = sorted({int(r["instance"]) for r in rs})
        obj = defaultdict(dict)  # method -> instance -> minutes
        stats = {}
        for m in methods:
            mine = [r for r in rs if r["method"] == m]
            ok = [r for r in mine if r["status"] == OK]
            vals = [float(r["mission_time_min"]) for r in ok]
            for r in ok:
                obj[m][int(r["instance"])] = float(r["mission_time_min"])
            secs = [float(r["seconds"]) for r in mine if r["seconds"] not in ("", None)]
            fails = [r for r in mine if r["status"] != OK]
            stats[m] = {"n": len(mine), "ok": len(ok), "failed": len(fails),
                        "fallbacks": sum(1 for r in ok if r.get("fallback")),
                        "fail_examples": [f"{r['instance_name'] or r['instance']}: {r['status']}: {r['message']}"
                                          for r in fails[:3]],
                        "mean": statistics.fmean(vals) if vals else math.nan,
                        "sd": statistics.stdev(vals) if len(vals) > 1 else 0.0 if vals else math.nan,
                        "min": min(vals) if vals else math.nan,
                        "time": statistics.fmean(secs) if secs else math.nan,
                        "values": vals}
        means = [s["mean"] for s in stats.values() if s["ok"] and not math.isnan(s["mean"])]
        best = min(means) if means else math.nan
        wins = defaultdict(int)
        for k in instances:
            cand = {m: obj[m][k] for m in methods if k in obj[m]}
            if not cand:
                continue
            low = min(cand.values())
            for m, v in cand.items():
                if v <= low + WIN_TOL_MIN:
                    wins[m] += 1
        for m, s in stats.items():
            s["gap"] = (s["mean"] - best) / best * 100.0 if s["ok"] and best == best else math.nan
            s["win"] = 100.0 * wins[m] / len(instances) if instances else math.nan
        out[config] = {"group": rs[0]["group"], "team": rs[0]["team"], "n": len(instances), "methods": stats}
    return out


def _fmt(x, nd=1):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def markdown(stats: dict, include_paper: bool = True, title: str | None = None, level: int = 2) -> str:
    groups = defaultdict(dict)
    for config, s in stats.items():
        groups[s["group"]][s["team"]] = (config, s)
    lines = [f"# {title}", ""] if title else []
    for group in sorted(groups, key=lambda g: (int(g.split("G")[0][1:]), g)):
        teams = sorted(groups[group], key=_team_key)
        ns = sorted({groups[group][t][1]["n"] for t in teams})
        lines.append(f"{'#' * level} {group} (N = {', '.join(map(str, ns))} instances per team)")
        lines.append("")
        cells = " | ".join(f"{t} Obj. (min) | {t} Gap % | {t} Time (s) | {t} Win %" for t in teams)
        head = f"| Method | {cells} |"
        lines += [head, "|" + "---|" * (1 + 4 * len(teams))]
        methods = list(dict.fromkeys(m for t in teams for m in groups[group][t][1]["methods"]))
        notes = []
        for m in methods:
            cells = []
            for t in teams:
                s = groups[group][t][1]["methods"].get(m)
                if s is None:
                    cells += ["", "", "", ""]
                    continue
                objc = f"{_fmt(s['mean'])} ± {_fmt(s['sd'])} ({_fmt(s['min'])})"
                if s["failed"]:
                    objc += f" **{s['failed']}/{s['n']} failed**"
                    notes += [f"- {m} {t}: {e}" for e in s["fail_examples"]]
                if s["fallbacks"]:
                    objc += f" ({s['fallbacks']} fallback)"
                cells += [objc, _fmt(s["gap"]), _fmt(s["time"], 2), _fmt(s["win"], 0)]
            lines.append(f"| {m} | " + " | ".join(cells) + " |")
        if include_paper:
            for pm, label in PAPER_LABELS.items():
                cells, any_ = [], False
                for t in teams:
                    v = PAPER.get(f"{group}-{t}", {}).get(pm)
                    if v is None:
                        cells += ["", "", "", ""]
                        continue
                    any_ = True
                    cells += [f"{v[0]:.1f} ± {v[1]:.1f}", f"{v[2]:.1f}", f"{v[3]:.1f}", ""]
                if any_:
                    lines.append(f"| *paper {label}* | " + " | ".join(cells) + " |")
        lines.append("")
        if notes:
            lines += ["Failures:", ""] + notes + [""]
    if include_paper:
        lines.append("Rows in *italics* are the paper's published numbers (100 instances each, their machine; their "
                     "gap is to the paper's best method). Gap and win rate of our rows are among the rows measured "
                     "here.")
    return "\n".join(lines) + "\n"


def plots(stats: dict, out_dir) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups = defaultdict(dict)
    for config, s in stats.items():
        groups[s["group"]][s["team"]] = s
    written = []
    for group, by_team in groups.items():
        teams = sorted(by_team, key=_team_key)
        fig, axes = plt.subplots(1, len(teams), figsize=(4.2 * len(teams), 4.2), squeeze=False)
        for ax, t in zip(axes[0], teams):
            ms = [m for m, s in by_team[t]["methods"].items() if s["values"]]
            if ms:
                ax.boxplot([by_team[t]["methods"][m]["values"] for m in ms], showmeans=True)
                ax.set_xticks(range(1, len(ms) + 1), ms, rotation=30, ha="right", fontsize=8)
            ax.set_title(f"{group} team {t}")
            ax.set_ylabel("mission time (min)")
            ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        path = out_dir / f"{group}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def write_report(out_dir, include_paper: bool = True, title: str | None = None) -> str:
    out_dir = Path(out_dir)
    rows = read_rows(out_dir / CSV_NAME)
    if not rows:
        raise InputError(str(out_dir / CSV_NAME), "no bench results to report (missing or empty CSV)")
    stats = compute(rows)
    text = markdown(stats, include_paper, title)
    pngs = plots(stats, out_dir / "plots")
    text += "\nPlots: " + ", ".join(f"plots/{p.name}" for p in pngs) + "\n"
    text += runs_section(out_dir, {r.get("run") or "" for r in rows})
    (out_dir / "summary.md").write_text(text)
    return text


def runs_section(out_dir, used=None) -> str:
    """Where each run of OUT/results.csv ran (OUT/runs.jsonl): times are only comparable within one."""
    from . import machine

    runs = machine.read_runs(out_dir)
    lines = [f"- {rid}: {r.get('date', '?')}, commit {r.get('commit') or '?'}, {machine.describe(r)}; "
             f"`{r.get('command', '?')}`" for rid, r in runs.items() if used is None or rid in used]
    if not lines:
        return ""
    return "\nRuns (the `run` column; seconds are comparable only within one run):\n\n" + "\n".join(lines) + "\n"


def save_figure(fig, path) -> Path:
    """Write a matplotlib figure as a PNG (folders made) and close it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def append_section(out_dir, text: str, png: Path | None) -> str:
    """Append a markdown section (and a line naming its plot) to OUT/summary.md; returns what was added."""
    added = "\n" + text + (f"\nPlot: plots/{png.name}\n" if png else "")
    with (Path(out_dir) / "summary.md").open("a") as f:
        f.write(added)
    return added
