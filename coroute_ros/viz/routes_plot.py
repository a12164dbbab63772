"""PNG of a plan: roads, task points, each UAV's sorties in its own colour, each UGV's road path,
the recharge rendezvous, and the mission time in the title."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..problem.instance import Instance  # noqa: E402
from ..simulation.simulator import SimResult  # noqa: E402

KM = 1000.0


def draw_routes(ax, inst: Instance, plan, result: SimResult, title: str | None = None) -> None:
    roads = inst.roads
    for a, b in roads.edges:
        ax.plot(roads.nodes[[a, b], 0] / KM, roads.nodes[[a, b], 1] / KM, color="0.75", lw=3, zorder=1,
                solid_capstyle="round")
    pos = inst.positions / KM
    g = inst.is_ground
    ax.scatter(pos[~g, 0], pos[~g, 1], s=14, c="k", marker="o", label="aerial point", zorder=3)
    ax.scatter(pos[g, 0], pos[g, 1], s=40, c="tab:green", marker="s", label="ground point", zorder=3)
    d = inst.task(inst.depot)
    ax.scatter([d.x / KM], [d.y / KM], s=160, marker="*", c="gold", edgecolors="k", label="depot", zorder=5)
    uav_colours = plt.get_cmap("tab10")
    for k, name in enumerate(inst.team.uavs):
        start = inst.uav_start(name)
        xy = [inst.positions[inst.index(start.at)]]
        for step in plan.uavs.get(name, []):
            if inst.has_task(step.point):
                xy.append(inst.positions[inst.index(step.point)])
        xy = np.array(xy) / KM
        ax.plot(xy[:, 0], xy[:, 1], color=uav_colours(k % 10), lw=1.2, alpha=0.9, label=name, zorder=2)
    ugv_styles = ["-", "--", "-.", ":"]
    for k, name in enumerate(inst.team.ugvs):
        path_nodes = []
        for timing in result.timelines.get(name, []):
            path_nodes.extend(timing.road_path or [])
        if path_nodes:
            xy = roads.nodes[path_nodes] / KM
            ax.plot(xy[:, 0], xy[:, 1], color="tab:red", lw=2.2, ls=ugv_styles[k % 4], alpha=0.8,
                    label=f"{name} (road)", zorder=2)
    stops = [(t.point, t.start_s) for name in inst.team.ugvs for t in result.timelines.get(name, [])]
    for point, start in stops:
        p = inst.task(point)
        ax.scatter([p.x / KM], [p.y / KM], s=110, facecolors="none", edgecolors="tab:red", lw=1.5, zorder=4)
    if stops:
        ax.scatter([], [], s=110, facecolors="none", edgecolors="tab:red", label="recharge rendezvous")
    ax.set_aspect("equal")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.grid(alpha=0.3)
    ax.set_title(title or f"{inst.name}: mission time {result.mission_time_s / 60:.1f} min")


def save_routes_png(inst: Instance, plan, result: SimResult, path, title: str | None = None) -> None:
    fig, ax = plt.subplots(figsize=(8, 8))
    draw_routes(ax, inst, plan, result, title)
    ax.legend(loc="upper left", fontsize=7, ncol=2, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
