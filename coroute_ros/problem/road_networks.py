"""Road networks other than the paper's, by name: `paper`, `grid:RxC[:SPACING_M]` (a street grid)
and `planar:N[:SEED]` (N random junctions joined as a relative neighbourhood graph: planar,
connected, a few roads per junction). Unless a spacing is given, both span the paper's road box
(3-10 km x 5-12 km), so the task areas stay comparable."""
from __future__ import annotations

import numpy as np

from .errors import InstanceError
from .roads import RoadNetwork, paper_road_network

BOX_ORIGIN_M = (3000.0, 5000.0)
BOX_SPAN_M = 7000.0
MAX_NODES = 2500  # all-pairs tables are [n, n]


def grid_road_network(rows: int, cols: int, spacing_m: float | None = None) -> RoadNetwork:
    if rows < 1 or cols < 1 or rows * cols < 2:
        raise InstanceError("roads", f"a grid needs at least 2 nodes, got {rows}x{cols}")
    step = spacing_m if spacing_m is not None else BOX_SPAN_M / max(rows - 1, cols - 1, 1)
    nodes = [(BOX_ORIGIN_M[0] + c * step, BOX_ORIGIN_M[1] + r * step) for r in range(rows) for c in range(cols)]
    edges = [(r * cols + c, r * cols + c + 1) for r in range(rows) for c in range(cols - 1)]
    edges += [(r * cols + c, (r + 1) * cols + c) for r in range(rows - 1) for c in range(cols)]
    return RoadNetwork(np.array(nodes), edges)


def planar_road_network(count: int, seed: int = 0) -> RoadNetwork:
    """Relative neighbourhood graph: i-j is a road unless some k is closer to both than they are
    to each other. It contains the minimum spanning tree (so it is connected) and is planar."""
    if count < 2:
        raise InstanceError("roads", f"a planar network needs at least 2 nodes, got {count}")
    rng = np.random.default_rng(seed)
    nodes = np.array(BOX_ORIGIN_M) + rng.random((count, 2)) * BOX_SPAN_M
    d = np.hypot(nodes[:, None, 0] - nodes[None, :, 0], nodes[:, None, 1] - nodes[None, :, 1])
    edges = []
    for i in range(count):
        # max(d[i, k], d[j, k]) < d[i, j] for some k blocks i-j
        blocked = (np.maximum(d[i][None, :], d) < d[i][:, None]).any(axis=1)
        edges += [(i, j) for j in range(i + 1, count) if not blocked[j]]
    return RoadNetwork(nodes, edges)


def road_network(spec: str | None) -> RoadNetwork:
    """The network a spec names (see the module docstring); bad specs are an InstanceError on `roads`."""
    if spec in (None, "", "paper"):
        return paper_road_network()
    kind, _, rest = spec.partition(":")
    parts = rest.split(":") if rest else []
    try:
        if kind == "grid" and 1 <= len(parts) <= 2:
            rows, cols = (int(v) for v in parts[0].lower().split("x"))
            spacing = float(parts[1]) if len(parts) == 2 else None
            if spacing is not None and not spacing > 0:
                raise ValueError
            _check_size(rows * cols, spec)
            return grid_road_network(rows, cols, spacing)
        if kind == "planar" and 1 <= len(parts) <= 2:
            count = int(parts[0])
            _check_size(count, spec)
            return planar_road_network(count, int(parts[1]) if len(parts) == 2 else 0)
    except ValueError:
        pass
    raise InstanceError("roads", f"unknown road network {spec!r}; use paper, grid:RxC[:SPACING_M] or planar:N[:SEED]")


def _check_size(count: int, spec: str) -> None:
    if count > MAX_NODES:
        raise InstanceError("roads", f"{spec!r} has {count} nodes; at most {MAX_NODES}")


def spec_tag(spec: str | None) -> str:
    """The spec as a name fragment: 'grid:4x4' -> 'grid4x4', paper -> ''."""
    if spec in (None, "", "paper"):
        return ""
    return spec.replace(":", "").replace(".", "_")
