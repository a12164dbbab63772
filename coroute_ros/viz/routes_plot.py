"""PNG of a plan: roads, task points, each UAV's sorties in its own colour, each UGV's road path,
the recharge rendezvous, and the mission time in the title. Roads follow their true shape; on a
real map whose roads cover a small part of the mission area, an inset zooms on them, and the map's
attribution (OpenStreetMap contributors, ODbL) is printed on the figure."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..problem.instance import Instance  # noqa: E402
from ..simulation.simulator import SimResult  # noqa: E402

KM = 1000.0


def _ugv_polylines(inst: Instance, result: SimResult) -> dict:
    """UGV name -> [k, 2] metres along the true road geometry of everything it drove."""
    out = {}
    for name in inst.team.ugvs:
        nodes = [n for timing in result.timelines.get(name, []) for n in (timing.road_path or [])]
        parts = [inst.roads.edge_polyline(a, b)[1:] for a, b in zip(nodes, nodes[1:]) if a != b]
        if nodes:
            out[name] = np.concatenate([inst.roads.nodes[nodes[0]][None, :]] + parts)
    return out


def draw_roads(ax, inst: Instance, lw: float, color: str = "0.7") -> None:
    """Every road on its true shape, in km."""
    roads = inst.roads
    for k in range(len(roads.edges)):
        line = roads.edge_polyline_by_index(k) / KM
        ax.plot(line[:, 0], line[:, 1], color=color, lw=lw, zorder=1, solid_capstyle="round")


def draw_attribution(ax, inst: Instance, fontsize: float = 6) -> None:
    """A real map's attribution (OpenStreetMap contributors, ODbL) in the panel's corner."""
    if inst.geo is not None and inst.geo.attribution:
        ax.annotate(inst.geo.attribution, (0.99, 0.01), xycoords="axes fraction", ha="right", va="bottom",
                    fontsize=fontsize, color="0.3", zorder=6)


def draw_routes(ax, inst: Instance, plan, result: SimResult, title: str | None = None) -> None:
    roads = inst.roads
    draw_roads(ax, inst, 3)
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
    ugv_lines = _ugv_polylines(inst, result)
    for k, name in enumerate(inst.team.ugvs):
        if name in ugv_lines:
            xy = ugv_lines[name] / KM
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
    lo, hi = roads.nodes.min(axis=0), roads.nodes.max(axis=0)
    span = np.ptp(inst.positions, axis=0).max()
    if inst.geo is not None and (hi - lo).max() < 0.25 * span:
        _road_inset(ax, inst, ugv_lines, lo, hi)
    draw_attribution(ax, inst)


def _road_inset(ax, inst: Instance, ugv_lines: dict, lo, hi) -> None:
    """A zoom on the road network: its shape, the ground points, the UGVs' drives."""
    inset = ax.inset_axes([0.645, 0.6, 0.34, 0.34])
    draw_roads(inset, inst, 1.2)
    g = inst.positions[inst.is_ground] / KM
    inset.scatter(g[:, 0], g[:, 1], s=16, c="tab:green", marker="s", zorder=3)
    for k, xy in enumerate(ugv_lines.values()):
        inset.plot(xy[:, 0] / KM, xy[:, 1] / KM, color="tab:red", lw=1.5, alpha=0.8, zorder=2)
    pad = 0.05 * (hi - lo).max()
    inset.set_xlim((lo[0] - pad) / KM, (hi[0] + pad) / KM)
    inset.set_ylim((lo[1] - pad) / KM, (hi[1] + pad) / KM)
    inset.set_aspect("equal")
    inset.tick_params(labelsize=6)
    inset.set_title("roads (zoom)", fontsize=7)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")


def save_routes_png(inst: Instance, plan, result: SimResult, path, title: str | None = None) -> None:
    fig, ax = plt.subplots(figsize=(8, 8))
    draw_routes(ax, inst, plan, result, title)
    ax.legend(loc="upper left", fontsize=7, ncol=2, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
