"""docs/RESULTS.md, generated: the latest result of each suite in bench/results/, with a summary at
the top (per suite: what it measures, the headline figure, the command, the machine).

    .venv/bin/python bench/make_results_doc.py        # writes docs/RESULTS.md and the README's table

Each suite folder holds results.csv (one row per plan, each naming its run) and runs.jsonl (per run:
date, commit, command, machine; bench/machine.py). Absolute times are shown only for runs whose CPU
model is recorded, always with it; comparisons of speed are only made within one run. The
disturbances folder is whole missions (bench/disturbances.py): its summary.md is taken as it is.
"""
from __future__ import annotations

import math
import re
import statistics
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from ..planners.defaults import BATTERY_RESERVE
from . import best_known, machine, optimum, pareto, vehicle_report
from .paper import PAPER
from .runner import CSV_NAME, OK, read_rows
from .suites import SUITES
from .summary import TEAM_ORDER, write_report

README_BEGIN = "<!-- results table: made by bench/make_results_doc.py from bench/results/table1 -->"
README_END = "<!-- end of results table -->"
DISTURBANCES = "disturbances/U15G5-uniform-2-1"
DIST_BEGIN = (f"<!-- disturbances table: made by bench/make_results_doc.py from bench/results/{DISTURBANCES}"
              "/summary.md -->")
DIST_END = "<!-- end of disturbances table -->"
# the cells the README shows: (world, reserve, watch)
DEFAULT_RESERVE = f"{BATTERY_RESERVE:.0%}"  # the planner node's, as the sweep's summary writes it
DIST_CELLS = [("none", "0%", "off"), ("none", DEFAULT_RESERVE, "on"), ("calm", DEFAULT_RESERVE, "on"),
              ("windy", "0%", "off"), ("windy", DEFAULT_RESERVE, "off"), ("windy", DEFAULT_RESERVE, "on"),
              ("windy", "20%", "off"), ("gusty", DEFAULT_RESERVE, "on"), ("gusty", "20%", "on")]
DRL = "drl:samples=1024"
GREEDY = "greedy-construct"
LABELS = {GREEDY: "greedy-construct", "drl-greedy": "DRL greedy", DRL: "DRL(1024)",
          "drl:samples=10240": "DRL(10240)", "drl:samples=1024:polish=0": "DRL(1024) no polish",
          "bilevel-gls:improve=false": "bilevel-gls, paper structure"}


@dataclass(frozen=True)
class Section:
    folder: str  # under bench/results
    title: str
    what: str
    kind: str = "bench"  # bench | disturbances


SECTIONS = [
    Section("table1", "Paper Table 1: U15G5 and U45G15", SUITES["table1"].description + "; the learned planner, the "
            "constructive floor and the bilevel heuristic on the same seeded instances"),
    Section("table2", "Paper Table 2: U60G20 and U75G25", SUITES["table2"].description),
    Section("table3", "Paper Table 3: larger teams", SUITES["table3"].description),
    Section("table4", "Paper Table 4: other task distributions", SUITES["table4"].description),
    Section("optimum", "Against the proven optimum", SUITES["optimum"].description),
    Section("certified", "Certified gaps at the paper's sizes", "DRL(1024) against the `lower-bound` method's "
            "certified bound (docs/PLANNERS.md) at U15G5 and U45G15 for every team of Table 1, the first 20 "
            "instances: a gap to a bound is at least the gap to the optimum"),
    Section("vehicles", "Other vehicles", SUITES["vehicles"].description),
    Section("large", "Larger missions", SUITES["large"].description),
    Section("best_known", "Against the best known plan", "DRL(1024) against the best plan any method found "
            "(DRL(10240) with 20 s of polish, bilevel-ts with 60 s), the first 20 instances of U15G5 1-1 and "
            "U45G15 2-2"),
    Section("reference30", "Against a run 30 times as long", "drl at its default budget (1.5 s at U15G5, 4.5 s at "
            "U45G15) against drl given 30 times that budget (its anytime rounds from fresh samples, the best kept), "
            "the first instances of U15G5 2-1, U45G15 2-1 and U45G15 2-2 (the U45G15 runs shared the 2 cores with "
            "another benchmark for most of their time, which leaves the longer run fewer rounds: its lead is if "
            "anything understated)"),
    Section("map_helsinki", "A real map: Helsinki", "U45G15 2-1 on the Helsinki OpenStreetMap extract "
            "(docs/MAPS.md): the shipped model, the model fine-tuned on that map, and bilevel-ts"),
    Section("pareto", "Mission time against the time budget", SUITES["pareto"].description, kind="pareto"),
    *(Section(f"disturbances/{config}", f"A world that is not the model{where}", SUITES["disturbances"].description,
              kind="disturbances")
      for config, where in (("U15G5-uniform-2-1", ""), ("U45G15-uniform-2-1", ": U45G15 2-1"),
                            ("U45G15-uniform-4-2", ": U45G15 4-2"))),
    Section("world_cost", "What a disturbed world itself costs", "the disturbance suite's U15G5 2-1 missions flown "
            "by a planner that knows the world from its first plan (its means and its noise) and by the planner "
            "node's defaults, which learn it; each preset as it is and steady (its biases alone, no noise): "
            "`bench/world_cost.py`", kind="table"),
    *(Section(f"disturbances-defaults/{config}", f"A world that is not the model, at the planner's defaults{where}",
              SUITES["disturbances-defaults"].description, kind="disturbances")
      for config, where in (("U15G5-uniform-2-1", ""), ("U45G15-uniform-2-1", ": U45G15 2-1"),
                            ("U45G15-uniform-4-2", ": U45G15 4-2"))),
]


# ---- small helpers ----------------------------------------------------------------------------

def _label(method: str) -> str:
    if method in LABELS:
        return LABELS[method]
    if method.startswith("drl:samples=1024:model="):
        return f"DRL(1024), {Path(method.split('model=', 1)[1]).stem}"
    return method


def _team_key(team: str):
    return (TEAM_ORDER.index(team) if team in TEAM_ORDER else len(TEAM_ORDER), team)


def _group_key(group: str):
    m = re.match(r"U(\d+)G(\d+)", group)
    return (int(m.group(1)) if m else 0, group)


def _ok_by(rows):
    """(config, method) -> {instance: minutes}; (config, method) -> [seconds]; (config, method) -> runs."""
    t, s, runs = defaultdict(dict), defaultdict(list), defaultdict(set)
    for r in rows:
        key = (r["config"], r["method"])
        runs[key].add(r.get("run") or "")
        if r["status"] == OK:
            t[key][int(r["instance"])] = float(r["mission_time_min"])
            if r["seconds"] not in ("", None):
                s[key].append(float(r["seconds"]))
    return t, s, runs


def _ratio_of_means(a: dict, b: dict) -> float | None:
    """mean(a) / mean(b) over the instances both solved."""
    common = sorted(set(a) & set(b))
    if not common:
        return None
    return statistics.fmean(a[k] for k in common) / statistics.fmean(b[k] for k in common)


def _run_letters(runs: dict) -> dict:
    return {rid: chr(ord("a") + i) for i, rid in enumerate(runs)}


def _runs_text(runs: dict, used: set) -> str:
    letters = _run_letters(runs)
    lines = []
    for rid, rec in runs.items():
        if rid not in used:
            continue
        model = f" Model: {rec['model']}." if rec.get("model") else ""
        dirty = " (with uncommitted changes)" if rec.get("dirty") else ""
        lines.append(f"- [{letters[rid]}] {rec.get('date', '?')}, commit `{rec.get('commit') or '?'}`{dirty}, on "
                     f"{machine.describe(rec)}.{model} Command: `{rec.get('command', '?')}`")
    return "\n".join(lines)


def _fmt(x, nd=1):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


# ---- a bench folder ---------------------------------------------------------------------------

def bench_table(rows, runs: dict) -> str:
    """Per size and distribution: one row per team, one column per method (mean mission time, and the
    median seconds per instance where the run's machine is recorded), the paper's DRL(10240) and best
    heuristic where it has them."""
    t, s, mruns = _ok_by(rows)
    letters = _run_letters(runs)
    groups = defaultdict(dict)
    counts = defaultdict(lambda: defaultdict(int))
    for r in rows:
        groups[r["group"]][r["team"]] = r["config"]
        counts[r["config"]][r["method"]] += 1
    methods = list(dict.fromkeys(r["method"] for r in rows))
    out = []
    for group in sorted(groups, key=_group_key):
        teams = sorted(groups[group], key=_team_key)
        mine = [m for m in methods if any((groups[group][tm], m) in mruns for tm in teams)]
        paper = [c for c in ("drl:samples=10240", "heuristic") if any(
            (PAPER.get(f"{group}-{tm}") or {}).get(c) or (c == "heuristic" and PAPER.get(f"{group}-{tm}"))
            for tm in teams)]
        head = []
        for m in mine:
            ids = sorted({rid for tm in teams for rid in mruns.get((groups[group][tm], m), ())})
            head.append(f"{_label(m)} [{','.join(letters.get(i, '?') for i in ids)}]")
        head += [{"drl:samples=10240": "paper DRL(10240)", "heuristic": "paper best heuristic"}[c] for c in paper]
        out += [f"**{group}** (mean mission time, min; in brackets the median seconds per instance, on the run's "
                f"machine)", "", "| team | N | " + " | ".join(head) + " |", "|---" * (len(head) + 2) + "|"]
        for tm in teams:
            config = groups[group][tm]
            n = max(counts[config].values())
            cells = []
            for m in mine:
                v = t.get((config, m))
                if not v:
                    cells.append("-" if (config, m) not in mruns else f"0 of {counts[config][m]} feasible")
                    continue
                cell = _fmt(statistics.fmean(v.values()))
                if len(v) != n:
                    cell += f" (N = {len(v)})"
                ids = mruns[(config, m)]
                if len(ids) == 1 and machine.times_known(runs.get(next(iter(ids)))) and s.get((config, m)):
                    cell += f" ({statistics.median(s[(config, m)]):.2f} s)"
                failed = counts[config][m] - len(v)
                if failed:
                    cell += f" **{failed} failed**"
                cells.append(cell)
            p = PAPER.get(config) or {}
            for c in paper:
                if c == "heuristic":
                    heur = [v[0] for k, v in p.items() if k.startswith("bilevel")]
                    cells.append(_fmt(min(heur)) if heur else "-")
                else:
                    cells.append(_fmt(p[c][0]) if c in p else "-")
            out.append(f"| {tm} | {n} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)


def headline(folder: str, rows) -> str:
    """The one figure a reader of the suite wants first."""
    t, _s, _r = _ok_by(rows)
    configs = sorted({r["config"] for r in rows})
    if folder in ("table1", "table2", "table3", "table4"):
        parts = []
        drl = [(c, _ratio_of_means(t[(c, DRL)], t[(c, GREEDY)])) for c in configs if (c, DRL) in t and (c, GREEDY) in t]
        drl = [(c, x) for c, x in drl if x]
        if drl:
            paper = [(c, statistics.fmean(t[(c, DRL)].values()), PAPER[c]["drl:samples=10240"][0])
                     for c, _ in drl if "drl:samples=10240" in (PAPER.get(c) or {})]
            parts.append(f"DRL(1024) averages {statistics.fmean(x for _, x in drl):.2f} of greedy-construct's mission "
                         f"time ({min(x for _, x in drl):.2f}-{max(x for _, x in drl):.2f} over {len(drl)} "
                         "configurations)")
            if paper:
                below = sum(1 for _, ours, theirs in paper if ours <= theirs)
                parts.append(f"at or below the paper's DRL(10240) in {below} of {len(paper)}")
        bil = []
        for c in configs:
            means = [(statistics.fmean(v.values()), m) for (cc, m), v in t.items()
                     if cc == c and m.startswith("bilevel-") and ":" not in m and v]
            if means and (c, GREEDY) in t:
                best = min(means)[1]
                bil.append(_ratio_of_means(t[(c, best)], t[(c, GREEDY)]))
        bil = [x for x in bil if x]
        if bil:
            parts.append(f"the best bilevel row (10 s) averages {statistics.fmean(bil):.2f} of greedy-construct")
        return "; ".join(parts) or "-"
    if folder == "optimum":
        g = optimum.gaps(rows)
        parts = []
        for c in ("U6G4-uniform-1-1", "U6G4-uniform-2-1", "U6G4-uniform-2-2"):
            st = (g.get(c) or {}).get("methods", {}).get(DRL)
            if st:
                parts.append(f"{c.replace('-uniform-', ' ')} (10 tasks, paper roads): DRL(1024) "
                             f"{round(st['mean'], 2) + 0.0:.2f} % above the optimum on average, "
                             f"{st['at_ref']:.0f} % of instances at it")
        two = [(c, st) for c, t in sorted(g.items()) if (st := t["methods"].get("drl:time_limit=2"))]
        if two:
            parts.append(f"drl with 2 s: {max(st['max'] for _, st in two) + 0.0:.2f} % from the optimum at worst over "
                         f"{sum(st['n'] for _, st in two)} missions of {len(two)} configurations")
        return "; ".join(parts) or "-"
    if folder == "certified":
        g = optimum.gaps(rows)
        parts = [f"{c.replace('-uniform-', ' ')}: DRL(1024) at most {st['mean']:.1f} % above the optimum on average "
                 f"(worst {st['max']:.1f} %)" for c in ("U15G5-uniform-2-1", "U45G15-uniform-2-1")
                 if (st := (g.get(c) or {}).get("methods", {}).get(DRL))]
        return "; ".join(parts) or "-"
    if folder == "vehicles":
        tab = vehicle_report.table(rows)
        parts = []
        for key in ("U45G15 2-1", "U45G15 1-1", "U15G5 2-1"):
            sel = [r for r in tab if r["vehicles"] != "paper" and vehicle_report._size_team(r["config"]) == key
                   and r["vs_bilevel"]]
            if sel:
                parts.append(f"{key}, the {len(sel)} non-paper vehicle sets: DRL(1024) / bilevel-ts "
                             f"{statistics.fmean(r['vs_bilevel'] for r in sel):.3f}, DRL(1024) / greedy-construct "
                             f"{statistics.fmean(r['vs_greedy'] for r in sel):.3f}")
        return "; ".join(parts) or "-"
    if folder == "large":
        parts = []
        for c in configs:
            if (c, DRL) in t:
                bits = [f"{other} {_ratio_of_means(t[(c, DRL)], t[(c, other)]):.2f}" for other in ("bilevel-ts", GREEDY)
                        if (c, other) in t]
                size, team = c.split('-')[0], f"{c.split('-')[-2]}-{c.split('-')[-1]}"
                parts.append(f"{size} {team}: DRL(1024) / " + ", / ".join(bits))
        return "; ".join(parts) or "-"
    if folder == "best_known":
        return "; ".join(f"{r['config'].replace('-uniform-', ' ')}: DRL(1024) {r['mean']:.2f} % above the best known "
                         f"({r['at_best']:.0f} % of instances at it)" for r in best_known.table(rows)) or "-"
    if folder == "reference30":
        parts = []
        for c in configs:
            ref = next((m for cc, m in sorted(t) if cc == c and m.startswith("drl:time_limit=")), None)
            x = _ratio_of_means(t[(c, "drl")], t[(c, ref)]) if ref and (c, "drl") in t else None
            if x:
                parts.append(f"{c.replace('-uniform-', ' ')}: drl at its default budget {100 * (x - 1):.1f} % above "
                             f"{ref.split(':', 1)[1].replace('time_limit=', '')} s")
        return "; ".join(parts) or "-"
    if folder == "map_helsinki":
        parts = []
        for c in configs:
            for m in sorted({m for (cc, m) in t if cc == c and m.startswith("drl")}):
                x = _ratio_of_means(t[(c, m)], t[(c, "bilevel-ts")]) if (c, "bilevel-ts") in t else None
                if x:
                    parts.append(f"{_label(m)} / bilevel-ts {x:.3f}")
        return "; ".join(parts) or "-"
    return "-"


def _latest_run(runs: dict) -> dict:  # noqa: D401 -- the run with the latest id
    return max(runs.values(), key=lambda r: r.get("run", "")) if runs else {}


def bench_section(root: Path, sec: Section, doc_dir: Path) -> tuple[str, dict]:
    d = root / sec.folder
    rows = read_rows(d / CSV_NAME)
    runs = machine.read_runs(d)
    write_report(d, include_paper=sec.folder.startswith("table"))
    optimum.append_to_report(d, rows)
    vehicle_report.append_to_report(d, rows)
    best_known.append_to_report(d, rows)
    used = {r.get("run") or "" for r in rows}
    head = headline(sec.folder, rows)
    rel = Path("..") / d.relative_to(root.parent.parent) if root.parent.parent in d.parents else d
    text = [f"## {sec.title} (`{sec.folder}`)", "", sec.what + ".", "", f"**Headline:** {head}.", "",
            f"Runs (`{rel}/runs.jsonl`; each column names its runs):", "", _runs_text(runs, used), ""]
    if not any(machine.times_known(runs.get(u)) for u in used):
        text += ["Seconds per instance are not shown: the CPU model of these runs was not recorded "
                 "(rerun the commands to measure them on a known machine).", ""]
    if sec.folder == "certified":  # the bound itself, not the plan the bound method hands beside it
        text += [_certified_table(rows), ""]
    elif sec.folder != "vehicles":  # there, the ratio table below says it in one table
        text.append(bench_table(rows, runs))
    if sec.folder == "optimum":
        text += [_optimum_table(rows), ""]
    if sec.folder == "vehicles":
        text += [vehicle_report.markdown(vehicle_report.table(rows)).replace("## DRL under other vehicles\n", ""), ""]
    if sec.folder == "best_known":
        text += [best_known.markdown(best_known.table(rows)).split("\n", 2)[2], ""]
    pngs = sorted((d / "plots").glob("*.png"))
    if pngs:
        text.append("Plots: " + ", ".join(f"[{p.stem}]({rel}/plots/{p.name})" for p in pngs))
        text.append("")
    return "\n".join(text), {"title": sec.title, "folder": sec.folder, "what": sec.what, "headline": head,
                             "runs": [r for k, r in runs.items() if k in used]}


def _certified_table(rows) -> str:
    """Per configuration: DRL(1024)'s mean mission time, the certified bound's, and the gap between."""
    g = optimum.gaps(rows)
    bounds = defaultdict(list)
    for r in rows:
        if r["method"] == "lower-bound" and r["status"] == "ok" and r.get("bound_min"):
            bounds[r["config"]].append(float(r["bound_min"]))
    lines = ["Mean mission time (min) of DRL(1024) and the mean certified bound; the gap % is taken per instance "
             "(mission time - bound) / bound, at least the gap to the optimum:", "",
             "| config | N | DRL(1024) | bound | bound / DRL(1024) | mean gap % | worst gap % |",
             "|---|---|---|---|---|---|---|"]
    for c in sorted(g, key=lambda c: (c.split("-")[0], c.split("-")[-2:])):
        st, b = g[c]["methods"].get(DRL), bounds.get(c)
        if not st or not b:
            continue
        drl = statistics.fmean(float(r["mission_time_min"]) for r in rows
                               if r["config"] == c and r["method"] == DRL and r["status"] == "ok")
        lines.append(f"| {c} | {st['n']} | {drl:.1f} | {statistics.fmean(b):.1f} | {statistics.fmean(b) / drl:.2f} "
                     f"| {st['mean']:.1f} | {st['max']:.1f} |")
    return "\n".join(lines) + "\n"


def _optimum_table(rows) -> str:
    """Mean gap % to the proven optimum (share of instances at it), per configuration and method."""
    g = optimum.gaps(rows)
    methods = list(dict.fromkeys(m for c in g.values() for m in c["methods"] if m != "exact"))
    lines = ["Mean gap % to the proven optimum (in brackets: share of instances at it):", "",
             "| config | " + " | ".join(_label(m) for m in methods) + " |", "|---" * (len(methods) + 1) + "|"]
    for c in sorted(g, key=lambda c: (c.split("-")[-2:], c)):
        cells = []
        for m in methods:
            st = g[c]["methods"].get(m)
            cells.append(f"{round(st['mean'], 2) + 0.0:.2f} ({st['at_ref']:.0f} %)" if st else "-")  # no "-0.00"
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_section(root: Path, sec: Section) -> tuple[str, dict]:
    """A folder's summary.md as its sweep or script wrote it, with its run (runs.jsonl), a headline and
    its plot: the disturbance sweeps' and the `table` kind's."""
    d = root / sec.folder
    summary = (d / "summary.md").read_text().strip() if (d / "summary.md").exists() else "(no summary.md yet)"
    runs = machine.read_runs(d)
    rec = _latest_run(runs)
    command = (rec or {}).get("command") or (
        (d / "COMMAND.md").read_text().strip() if (d / "COMMAND.md").exists() else
        f"coroute bench --suite disturbances --configs {d.name.split('-')[0]} --out "
        f"{d.parent.relative_to(root.parent.parent)}")
    where = machine.describe(rec) if rec else "not recorded in this folder"
    head = _disturbances_headline(summary) if sec.kind == "disturbances" else _windy_rows_headline(summary)
    rel = Path("..") / d.relative_to(root.parent.parent)
    text = [f"## {sec.title} (`{sec.folder}`)", "", sec.what[0].upper() + sec.what[1:] + ".", "",
            f"**Headline:** {head}.", "",
            f"Command: `{command}`" if "\n" not in command else command, "", f"Machine: {where}.", "",
            "From `summary.md` there, as the sweep wrote it:", "", summary, ""]
    if (d / "disturbances.png").exists():
        text += [f"![Disturbed missions]({rel}/disturbances.png)", ""]
    return "\n".join(text), {"title": sec.title, "folder": sec.folder, "what": sec.what, "headline": head,
                             "runs": [dict(rec, command=command)] if rec else [], "machine": where,
                             "command": command}


def _windy_rows_headline(summary: str) -> str:
    """From a script's table (bench/world_cost.py): each windy row's time cost, by planner."""
    header, cells = _summary_cells(summary)
    cost = next((h for h in header if h.startswith("time vs")), None)
    return "; ".join(f"{c['world']}, the planner that {c['planner']}: {c[cost]}" for c in cells
                     if cost and c.get("world", "").startswith("windy")) or "see the table"


def pareto_section(root: Path, sec: Section) -> tuple[str, dict]:
    """The pareto suite's tables and plots, remade from its results.csv (bench/pareto.py)."""
    d = root / sec.folder
    rows = read_rows(d / CSV_NAME)
    table = pareto.curves(rows)
    body = pareto.write(d, table).replace("](plots/", f"]({Path('..') / d.relative_to(root.parent.parent)}/plots/")
    body = body.replace("## Mission time against the time budget\n", "", 1)
    runs = machine.read_runs(d)
    head = pareto.headline(table)
    letters = _run_letters(runs)
    by_method = defaultdict(set)
    for r in rows:
        by_method[r["method"].split(":")[0]].add(letters.get(r.get("run"), "?"))
    which = "; ".join(f"{m}: {', '.join(sorted(v))}" for m, v in sorted(by_method.items()))
    text = [f"## {sec.title} (`{sec.folder}`)", "", sec.what + ".", "", f"**Headline:** {head}.", "",
            _runs_text(runs, set(runs)), "", f"Rows by run: {which}.", "", body]
    return "\n".join(text), {"title": sec.title, "folder": sec.folder, "what": sec.what, "headline": head,
                             "runs": list(runs.values())}


def _summary_cells(summary: str) -> tuple[list, list]:
    """The sweep's summary.md table: (header, one dict per row)."""
    header, cells = None, []
    for line in summary.splitlines():
        if line.startswith("|") and "world" in line and header is None:
            header = [c.strip() for c in line.strip("|").split("|")]
        elif line.startswith("|") and header and not line.startswith("|---"):
            cells.append(dict(zip(header, (c.strip() for c in line.strip("|").split("|")))))
    return header or [], cells


def readme_disturbances(root="bench/results") -> str:
    """The README's excerpt of the disturbance sweep: a few cells of its summary.md, its command."""
    d = Path(root) / DISTURBANCES
    if not (d / "summary.md").exists():
        return "(the sweep has not been run)\n"
    header, cells = _summary_cells((d / "summary.md").read_text())
    lost = next((h for h in header if h.startswith("missions losing")), None)
    cost = next((h for h in header if h.startswith("time vs")), None)
    if not lost or not cost:
        return f"See `bench/results/{DISTURBANCES}/summary.md`.\n"
    lines = ["| world | reserve | watch | missions losing a UAV | mission time against undisturbed (missions that "
             "lost none) |",
             "|---|---|---|---|---|"]
    for world, reserve, watch in DIST_CELLS:
        c = next((c for c in cells if c.get("world") == world and c.get("reserve", "").replace(" ", "") == reserve
                  and c.get("watch", "").startswith(watch)), None)
        if c:
            n = c.get("complete", "?/?").split("/")[-1]
            default = " (the defaults)" if (reserve, watch) == (DEFAULT_RESERVE, "on") else ""
            lines.append(f"| {world} | {reserve} | {watch}{default} | {c[lost]} of {n} | "
                         f"{'-' if 'nan' in c[cost] else c[cost]} |")
    rec = _latest_run(machine.read_runs(d))
    cmd = (rec.get("command") if rec
           else "coroute bench --suite disturbances --configs U15G5 --out bench/results/disturbances")
    where = f", on {machine.describe(rec)} ({rec.get('date', '?')})" if rec else ""
    title = (d / "title.txt").read_text().strip() if (d / "title.txt").exists() else DISTURBANCES
    return (f"{title}:\n\n" + "\n".join(lines) +
            f"\n\nMade by `{cmd}`{where}; all {len(cells)} cells: docs/RESULTS.md.\n")


def _disturbances_headline(summary: str) -> str:
    """From the sweep's table: missions losing a UAV in the windy world, with the planner's defaults
    (its battery reserve, the watch on) and with neither."""
    header, cells = _summary_cells(summary)
    lost = next((h for h in header if h.startswith("missions losing")), None)
    if not lost:
        return "see the table"

    def pick(world, reserve, watch):
        return next((c for c in cells if c.get("world") == world and c.get("reserve", "").replace(" ", "") == reserve
                     and c.get("watch", "").startswith(watch)), None)

    parts = []
    defaults = f"with the defaults ({DEFAULT_RESERVE} reserve, the watch on)"
    for label, (res, watch) in ((defaults, (DEFAULT_RESERVE, "on")),
                                ("with no reserve and no watch", ("0%", "off"))):
        c = pick("windy", res, watch)
        if c:
            parts.append(f"windy world, {label}: {c[lost]} missions of {c.get('complete', '?').split('/')[-1]} lose a "
                         "UAV")
    return "; ".join(parts) or "see the table"


# ---- the page ---------------------------------------------------------------------------------

def build(root="bench/results") -> str:
    root = Path(root)
    sections, summary = [], []
    for sec in SECTIONS:
        d = root / sec.folder
        if sec.kind == "disturbances":
            if not d.exists():
                continue
            text, info = summary_section(root, sec)
        elif sec.kind == "table":
            if not (d / "summary.md").exists():
                continue
            text, info = summary_section(root, sec)
        elif sec.kind == "pareto":
            if not (d / CSV_NAME).exists():
                continue
            text, info = pareto_section(root, sec)
        else:
            if not (d / CSV_NAME).exists():
                continue
            text, info = bench_section(root, sec, Path("docs"))
        sections.append(text)
        summary.append(info)
    lines = ["# Results", "",
             "The current state: the latest result of each benchmark in `bench/results/`. This page is generated by "
             "`.venv/bin/python bench/make_results_doc.py` (which also refreshes each folder's `summary.md` and "
             "plots); do not edit it by hand. What changed between versions is in `CHANGELOG.md` and the git log.",
             "", "## Summary", ""]
    for info in summary:
        lines += [f"- **{info['title']}** (`bench/results/{info['folder']}`): {info['what']}.",
                  f"  - Headline: {info['headline']}."]
        if info.get("runs"):
            lines.append("  - " + ("Run" if len(info["runs"]) == 1 else "Runs") + ":")
            for rec in sorted(info["runs"], key=lambda r: r.get("run", "")):
                model = f" (model: {rec['model']})" if rec.get("model") else ""
                lines.append(f"    - {rec.get('date', '?')}, {machine.describe(rec)}{model}: "
                             f"`{rec.get('command', '?')}`")
        else:
            lines.append(f"  - Command: `{info.get('command', '?')}`; machine: {info.get('machine', 'not recorded')}.")
        lines.append("")
    lines += ["## How to read these tables", "",
              "- Every mission time is the one the plan simulator recomputes (`coroute check`, docs/PROBLEM.md); "
              "every plan was checked, and a plan it rejects or a planner that crashes is counted as a failure, "
              "never left out.",
              "- Instance k of a configuration is `generate(..., seed=10000 + k)` (`coroute_ros/bench/suites.py`): "
              "every method and every team of one size sees the same task points. They are not the paper's "
              "test instances, which were never published: against the paper's columns this compares "
              "distributions, not instances.",
              "- The bilevel methods run to their time limit (10 s unless the label says otherwise). DRL(n) is "
              "the best of n sampled rollouts followed by the planner's default searches (`coroute plan --method "
              "drl`, README *Planners*).",
              "- A folder's rows can come from several runs (`coroute bench` resumes into the same CSV); each "
              "table column names its runs, and each run its date, commit, command and machine. Seconds are "
              "shown only for a run whose CPU model is recorded, on that run's machine: compare them only "
              "within one run. Runs recorded before the machine was written down say so.",
              "- The paper's columns are Mondal et al.'s published means (100 instances, their machine).", ""]
    return "\n".join(lines + sections).rstrip() + "\n"


def readme_table(root="bench/results") -> str:
    """The README's table: the latest learned-planner run of suite table1, one run, with its command
    and machine."""
    d = Path(root) / "table1"
    rows = read_rows(d / CSV_NAME)
    runs = machine.read_runs(d)
    drl_runs = ({r.get("run") for r in rows if r["method"] == DRL}
                or {r.get("run") for r in rows if r["method"].startswith("drl")}
                or {r.get("run") for r in rows})  # the latest run of the learned planner
    rid = max(drl_runs, key=lambda x: x or "") if drl_runs else None
    rec = runs.get(rid, {})
    mine = [r for r in rows if r.get("run") == rid]
    t, s, _ = _ok_by(mine)
    cols = [m for m in (GREEDY, "drl-greedy", DRL) if any(k[1] == m for k in t)]
    known = machine.times_known(rec)
    lines = ["| config | N | " + " | ".join(_label(m) for m in cols) +
             " | DRL(1024) / greedy-construct | paper DRL(10240) |", "|---" * (len(cols) + 4) + "|"]
    for config in sorted({r["config"] for r in mine}, key=lambda c: (_group_key(c),
                                                                     _team_key("-".join(c.split("-")[-2:])))):
        cells = []
        for m in cols:
            v = t.get((config, m))
            cell = _fmt(statistics.fmean(v.values())) if v else "-"
            if v and known and m != GREEDY and s.get((config, m)):
                cell += f" ({statistics.median(s[(config, m)]):.2f} s)"
            cells.append(cell)
        ratio = _ratio_of_means(t.get((config, DRL), {}), t.get((config, GREEDY), {}))
        paper = (PAPER.get(config) or {}).get("drl:samples=10240")
        n = max(len(v) for (c, _m), v in t.items() if c == config)
        lines.append(f"| {config.replace('-uniform-', ' ')} | {n} | " + " | ".join(cells) +
                     f" | {_fmt(ratio, 2)} | {_fmt(paper[0]) if paper else '-'} |")
    cmd = rec.get("command", "?")
    where = machine.describe(rec) if rec else "not recorded"
    return ("\n".join(lines) + "\n\nMean mission time (min) on the same seeded instances for every column"
            + (", median seconds per instance in brackets" if known else "") + f". Made by `{cmd}` on "
            f"{rec.get('date', '?')} (commit `{rec.get('commit') or '?'}`), on {where}.\n")


def write(root="bench/results", doc="docs/RESULTS.md", readme="README.md") -> list:
    """Write the results page, and the README's table between its markers (if it has them)."""
    written = []
    Path(doc).write_text(build(root))
    written.append(doc)
    rp = Path(readme)
    if rp.exists():
        text = original = rp.read_text()
        for begin, end, make in ((README_BEGIN, README_END, readme_table), (DIST_BEGIN, DIST_END, readme_disturbances)):
            if begin in text and end in text:
                head, rest = text.split(begin, 1)
                _old, tail = rest.split(end, 1)
                text = head + begin + "\n" + make(root) + end + tail
        if text != original:
            rp.write_text(text)
            written.append(readme)
    return written
