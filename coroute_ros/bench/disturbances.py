"""Whole missions in a disturbed world, in-process (`coroute bench --suite disturbances`): the
planner node's coordinator (mission/coordinator.py) and the mock fleet's body (mission/simulated_fleet.py),
with no DDS between them, so hundreds of missions fit in minutes.

The fleet runs in steps of `TICK_S` mission seconds; after each, the coordinator hears its events
and its state and ticks (the watch looks then), as the nodes do at their own rates. New task
points arrive at the second recharge event, as in the demo. A mission is one disturbance preset
and seed (mission/disturbance.py) and one set of planner settings (`PlannerSettings`: the battery
reserve, the watch, planning from measurement).
"""
from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass

from ..mission.coordinator import MissionCoordinator, PlannerSettings
from ..mission.disturbance import PRESETS, World
from ..mission.model import MissionModel
from ..problem.generator import generate, task_points_within_reach
from ..problem.params import VehicleParams
from .in_process import InProcessMission

GEOMETRY_RESERVE = 0.2  # instances are drawn for the largest reserve swept, so every cell plans the same tasks
NEW_TASKS_AT_EVENT = 2
NEW_TASKS = 3
TICK_S = 30.0  # mission seconds between the coordinator's looks at the fleet
CLOCK_SPEEDUP = 10.0  # mission seconds per "wall" second of the coordinator's clock (its fleet-speed estimate)
MAX_TICKS = 20000


@dataclass
class MissionOutcome:
    complete: bool
    uavs_lost: int
    reserve_breaches: int
    mission_s: float
    replans: int
    watch_replans: int
    failed_replans: int
    worst_margin: float  # lowest landing battery over the rating (-1: a UAV ran empty)
    wall_s: float
    latencies_s: list


def mission_instance(aerial, ground, uavs, ugvs, seed):
    """(instance, new-task message): drawn within the reach of the largest reserve swept."""
    inst = generate(aerial, ground, uavs, ugvs, seed=seed, params=VehicleParams(battery_reserve=GEOMETRY_RESERVE))
    tasks = json.dumps({"op": "add", "tasks": task_points_within_reach(inst, NEW_TASKS, seed)})
    return dataclasses.replace(inst, params=inst.params.with_reserve(0.0)), tasks


def run_mission(inst, new_tasks: str, preset, world_seed: int, settings: PlannerSettings,
                plan_fn=None, model: MissionModel | None = None, estimate=None) -> MissionOutcome:
    """One whole mission in the world `preset` (a preset's name or a mission/disturbance.Disturbance);
    `plan_fn(instance, seconds) -> (plan, method)` (default: the settings' method).
    `model` (a MissionModel of `inst`) and `estimate` (a mission/measured.WorldEstimate) replace the
    planner's own, for planners that know more than the fleet tells (bench/world_cost.py)."""
    t0 = time.perf_counter()
    flying = []  # the mission, once it flies: the coordinator's clock is its fleet's time
    coord = MissionCoordinator(model or MissionModel(inst), dataclasses.replace(settings),
                               clock=lambda: (flying[0].fleet.t if flying else 0.0) / CLOCK_SPEEDUP)
    if estimate is not None:
        coord.estimate = estimate
    coord.hold_wait_s = 0.0  # the fleet below holds as it is told: nothing to wait for
    full = inst.params.uav_battery_j
    stats = {"lost": 0, "worst": 1.0, "events_waited": 0, "failed": 0, "watch": 0}

    def observe(e):
        if e.type == "landed":
            stats["worst"] = min(stats["worst"], e.data["battery_j"] / full)
        if e.type == "battery_depleted":
            stats["lost"] += 1
            stats["worst"] = -1.0

    world = World(PRESETS[preset] if isinstance(preset, str) else preset, world_seed)
    mission = InProcessMission(coord, plan_fn, world, observe)
    flying.append(mission)
    f = mission.fleet
    idle = 0
    for _ in range(MAX_TICKS):
        evs = f.advance(f.t + TICK_S)
        waited = [e for e in evs if e.needs_ack]
        out = mission.tell(evs)
        if waited:
            stats["events_waited"] += 1
            if stats["events_waited"] == NEW_TASKS_AT_EVENT and not out.jobs:
                out.extend(coord.submit_tasks(new_tasks))
        out.extend(mission.look())
        if not out.jobs and waited and waited[-1].type == "routes_done":
            if coord.verdict is not None or not coord.model.has_pending():
                break
        for job, done, _, problems in mission.run_jobs(out.jobs):
            stats["watch"] += bool(job.reason and "predicted" in job.reason)
            stats["failed"] += bool(not done.plans or problems)
        idle = idle + 1 if f.stalled() and not out.jobs and not evs else 0
        if (f.stalled() and not out.jobs and coord.verdict is not None) or idle > 5:
            break  # over, or nothing moves and nothing will (a UAV waits for one that is down)
    ex = f.executed()
    breaches = sum(1 for v in f.violations if v["rule"] == "battery_reserve")
    complete = bool(coord.verdict and coord.verdict.get("complete"))
    return MissionOutcome(complete, stats["lost"], breaches, float(ex.mission_time_s), coord.model.replans,
                          stats["watch"], stats["failed"], stats["worst"], time.perf_counter() - t0,
                          list(coord.latencies[1:]))


PRESETS_SWEPT = ("none", "calm", "windy", "gusty")
RESERVES_SWEPT = (0.0, 0.03, 0.05, 0.10, 0.15, 0.20)  # 3 %: the planner node's floor
CSV_FIELDS = ("preset", "reserve", "watch", "mission", "complete", "uavs_lost", "reserve_breaches", "mission_min",
              "undisturbed_min", "replans", "watch_replans", "failed_replans", "worst_margin", "latency_p95_s")


def done_rows(path) -> dict:
    """(preset, reserve, watch, mission) -> row of a sweep's CSV at `path` ({} when there is none); a
    row cut short by a kill is left out, to be run again."""
    import csv
    from pathlib import Path

    if not Path(path).exists():
        return {}
    with open(path, newline="") as fh:
        return {(r["preset"], float(r["reserve"]), int(r["watch"]), int(r["mission"])): r
                for r in csv.DictReader(fh) if all(r.get(f) not in (None, "") for f in CSV_FIELDS)}


def sweep_settings(method: str, options: dict, reserve: float, watch: bool) -> PlannerSettings:
    """A cell's planner: `watch` on is today's planner node (the watch, the learned vehicles, the
    margin); off, the planner that replans only for queued changes, from the plan's prediction."""
    off = {} if watch else {"energy_margin": 0.0}
    known = {k: options[k] for k in ("samples",) if k in options}
    budget = float(options.get("time_limit", 0.5))
    return PlannerSettings(method=method, replan_time_budget=budget, battery_reserve=reserve, watch=watch,
                           learn_world=watch, **known, **off)


def sweep(config, missions: int, method: str, options: dict, out, presets=PRESETS_SWEPT, reserves=RESERVES_SWEPT,
          seed_base: int = 10000, progress=None) -> str:
    """Presets x reserves x watch (off, on) over `missions` missions of `config` (bench/suites.Config):
    writes OUT/disturbances.csv (a row a mission), OUT/summary.md (a row a cell) and
    OUT/disturbances.png; returns the summary. Each mission's time is compared with the same mission
    undisturbed, planned with no reserve and no watch. The rows are written as the missions end, and a
    rerun into the same folder runs only the missions it lacks (a sweep killed part way resumes)."""
    import csv
    from pathlib import Path

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    size = (config.aerial, config.ground, config.uavs, config.ugvs)
    drawn = [mission_instance(*size, seed_base + k) for k in range(missions)]
    # a row a mission, written as it ends: a rerun into the same folder keeps the whole rows it has (a row
    # cut short by a kill is run again) and runs the missions it lacks
    path = out / "disturbances.csv"
    done = done_rows(path)
    reference = {int(r["mission"]): float(r["undisturbed_min"]) * 60.0 for r in done.values()}
    cells = [(p, float(r), w) for p in presets for r in reserves for w in (False, True)]
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        writer.writeheader()
        writer.writerows(done.values())
        fh.flush()  # on disk before the first mission: a kill then loses none of them
        for n, (preset, reserve, watch) in enumerate(cells, 1):
            for k in range(missions):
                if (preset, reserve, int(watch), k) in done:
                    continue
                if k not in reference:
                    reference[k] = run_mission(*drawn[k], "none", k,
                                               sweep_settings(method, options, 0.0, False)).mission_s
                o = run_mission(*drawn[k], preset, k, sweep_settings(method, options, reserve, watch))
                lat = sorted(o.latencies_s)
                writer.writerow({
                    "preset": preset, "reserve": reserve, "watch": int(watch), "mission": k,
                    "complete": int(o.complete), "uavs_lost": o.uavs_lost, "reserve_breaches": o.reserve_breaches,
                    "mission_min": round(o.mission_s / 60, 2), "undisturbed_min": round(reference[k] / 60, 2),
                    "replans": o.replans, "watch_replans": o.watch_replans, "failed_replans": o.failed_replans,
                    "worst_margin": round(o.worst_margin, 4),
                    "latency_p95_s": round(lat[int(0.95 * (len(lat) - 1))], 4) if lat else 0.0})
                fh.flush()
            if progress is not None:
                progress(n, len(cells))
    title = f"{config.size} {config.team}, {method} {options}, {missions} missions a cell"
    (out / "title.txt").write_text(title + "\n")
    return report(out)


def report(out) -> str:
    """OUT/summary.md and OUT/disturbances.png from OUT/disturbances.csv (and OUT/title.txt); the summary."""
    import csv
    import statistics
    from pathlib import Path

    out = Path(out)
    with open(out / "disturbances.csv", newline="") as fh:
        rows = [{k: (v if k == "preset" else float(v)) for k, v in r.items()} for r in csv.DictReader(fh)]
    title = (out / "title.txt").read_text().strip() if (out / "title.txt").exists() else out.name
    presets = list(dict.fromkeys(r["preset"] for r in rows))
    reserves = sorted({r["reserve"] for r in rows})
    missions = len({r["mission"] for r in rows})
    lines = [f"{title}; time against the same missions undisturbed with no reserve and no watch", "",
             "| world | reserve | watch | complete | missions losing a UAV | UAVs lost | reserve breaches "
             "| time vs undisturbed (no loss) | replans | of them the watch's | replan p95 (s) | worst landing |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    summary = {}
    for preset in presets:
        for reserve in reserves:
            for watch in (False, True):
                cell = [r for r in rows if (r["preset"], r["reserve"], r["watch"]) == (preset, reserve, float(watch))]
                if not cell:
                    continue
                safe = [r for r in cell if r["complete"] and not r["uavs_lost"]]
                cost = (statistics.mean(r["mission_min"] / r["undisturbed_min"] - 1 for r in safe) if safe
                        else float("nan"))
                c = summary[(preset, reserve, watch)] = {
                    "complete": int(sum(r["complete"] for r in cell)), "losing": sum(1 for r in cell if r["uavs_lost"]),
                    "lost": int(sum(r["uavs_lost"] for r in cell)),
                    "breaches": int(sum(r["reserve_breaches"] for r in cell)), "cost": cost,
                    "replans": statistics.mean(r["replans"] for r in cell),
                    "watch": statistics.mean(r["watch_replans"] for r in cell),
                    "p95": max(r["latency_p95_s"] for r in cell), "worst": min(r["worst_margin"] for r in cell)}
                lines.append(f"| {preset} | {reserve:.0%} | {'on' if watch else 'off'} | {c['complete']}/{len(cell)} | "
                             f"{c['losing']} | {c['lost']} | {c['breaches']} | {cost:+.1%} | {c['replans']:.1f} | "
                             f"{c['watch']:.1f} | {c['p95']:.2f} | {c['worst']:.3f} |")
    text = "\n".join(lines) + "\n"
    (out / "summary.md").write_text(text)
    _plot(summary, presets, reserves, missions, title.split(" {")[0], out / "disturbances.png")
    return text


def _plot(summary, presets, reserves, missions, title, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    if len(reserves) == 1:  # one reserve (the planner's): bars a world, the watch off and on side by side
        xs = range(len(presets))
        for shift, watch in ((-0.2, False), (0.2, True)):
            cells = [summary[(p, float(reserves[0]), watch)] for p in presets]
            label = f"watch {'on' if watch else 'off'}"
            ax1.bar([x + shift for x in xs], [c["losing"] / missions for c in cells], 0.4, label=label)
            ax2.bar([x + shift for x in xs], [100 * c["cost"] for c in cells], 0.4, label=label)
        for ax in (ax1, ax2):
            ax.set_xticks(list(xs), presets)
        xlabel, title = "world", f"{title}, reserve {reserves[0]:.0%}"
    else:
        rs = [100 * r for r in reserves]
        for n, preset in enumerate(presets):
            colour = f"C{n}"  # one colour a world; the watch off dashed, on solid
            for watch, style in ((False, "--"), (True, "-")):
                cells = [summary[(preset, float(r), watch)] for r in reserves]
                label = f"{preset}, watch {'on' if watch else 'off'}"
                ax1.plot(rs, [c["losing"] / missions for c in cells], style, color=colour, marker="o", label=label)
                ax2.plot(rs, [100 * c["cost"] for c in cells], style, color=colour, marker="o", label=label)
        xlabel = "battery reserve (%)"
    ax1.set(xlabel=xlabel, ylabel="share of missions losing a UAV", title=f"UAVs lost ({title})")
    ax2.set(xlabel=xlabel, ylabel="mission time vs undisturbed (%)", title="the time safety costs")
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
