"""Figures of a mission over time: one panel per plan revision, like the paper's dynamic-adaptation
figures (visited points faded, open points solid, points added in that revision as asterisks,
routes still to fly drawn from the revision's effective time), and a last panel of what the fleet
actually executed. The roads and a map's attribution are drawn as in a plan's figure (routes_plot.py)."""
from __future__ import annotations

import math

from ..problem.instance import Instance
from ..simulation.plan import Plan
from .routes_plot import draw_attribution, draw_roads

COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
          "tab:olive", "tab:cyan", "tab:gray"]


def _draw(ax, inst: Instance, plan: Plan, from_s: float, new_tasks=(), title: str = "", active=None):
    timings = plan.timings or {}
    draw_roads(ax, inst, 2.5, color="0.55")
    done = {inst.depot}
    for name, steps in {**plan.uavs, **plan.ugvs}.items():
        for s, t in zip(steps, timings.get(name, [])):
            if t["end_s"] <= from_s + 1e-6:
                done.add(s.point)
    new_tasks = set(new_tasks)
    for t in inst.tasks:
        if t.id in new_tasks:
            ax.scatter(t.x / 1000, t.y / 1000, marker="*", s=140, color="crimson", zorder=4)
            continue
        ground = t.is_ground
        ax.scatter(t.x / 1000, t.y / 1000, marker="s" if ground else "o", s=28 if ground else 18,
                   color="darkgreen" if ground else "navy", alpha=0.2 if t.id in done else 1.0, zorder=3)
    d = inst.task(inst.depot)
    ax.scatter(d.x / 1000, d.y / 1000, marker="^", s=90, color="black", zorder=5)
    agents = list(inst.team.uavs) + list(inst.team.ugvs)
    for i, name in enumerate(agents):
        is_uav = name in inst.team.uavs
        if active is not None and name not in active:
            continue
        steps = (plan.uavs if is_uav else plan.ugvs).get(name, [])
        times = timings.get(name, [])
        if is_uav:
            prev = inst.task(inst.uav_start(name).at)
            px, py = prev.x, prev.y
        else:
            node = inst.ugv_start(name).at_node
            px, py = inst.roads.nodes[node]
        xs, ys = [], []
        for s, t in zip(steps, times):
            task = inst.task(s.point)
            if t["end_s"] > from_s + 1e-6:
                if not xs:
                    xs, ys = [px / 1000], [py / 1000]
                if not is_uav:
                    line = inst.roads.path_polyline(node, task.road_node)[1:] / 1000
                    xs.extend(line[:, 0])
                    ys.extend(line[:, 1])
                else:
                    xs.append(task.x / 1000)
                    ys.append(task.y / 1000)
            px, py = task.x, task.y
            if not is_uav:
                node = task.road_node
        if xs:
            ax.plot(xs, ys, color=COLORS[i % len(COLORS)], lw=1.0 if is_uav else 3.5, alpha=0.85 if is_uav else 0.6,
                    label=name, zorder=2 if is_uav else 1.5)
    ax.set_title(title, fontsize=9)
    draw_attribution(ax, inst, fontsize=5)
    ax.set_xlabel("x (km)", fontsize=7)
    ax.set_ylabel("y (km)", fontsize=7)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=6, loc="lower left", ncol=2)


def mission_figure(revisions: list, executed: tuple | None, path) -> None:
    """revisions: dicts {"number", "effective_s", "instance": Instance, "plan": Plan, "new_tasks",
    "mission_time_s", "active"}; executed: (Instance, Plan) or None."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = len(revisions) + (1 if executed else 0)
    cols = min(3, panels)
    rows = math.ceil(panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.8 * rows), squeeze=False)
    for ax, r in zip(axes.flat, revisions):
        team = r.get("active") or {"uavs": r["instance"].team.uavs, "ugvs": r["instance"].team.ugvs}
        title = (f"revision {r['number']} from {r['effective_s'] / 60:.0f} min: {len(team['uavs'])} UAV-"
                 f"{len(team['ugvs'])} UGV, predicted {r['mission_time_s'] / 60:.0f} min")
        _draw(ax, r["instance"], r["plan"], r["effective_s"], r.get("new_tasks", ()), title,
              set(team["uavs"]) | set(team["ugvs"]))
    if executed:
        inst, plan = executed
        ax = axes.flat[len(revisions)]
        mt = plan.mission_time_s
        _draw(ax, inst, plan, -1.0, (), "executed" + (f": mission time {mt / 60:.1f} min" if mt else ""))
    for ax in list(axes.flat)[panels:]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
