"""Road network: nodes, undirected edges with true lengths and shapes, all-pairs shortest road paths.

An edge is (i, j); its length is the one given (a real road, e.g. imported from OpenStreetMap), else
the length of its shape (the points a road passes between its ends), else the straight line. Every
shortest-path distance, and so the simulator, the environment and the heuristics, uses these lengths.
"""
from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

# The authors' network, in km: three straight roads meeting at the junction (6, 8).
_WEST_KM = [(6, 8), (5.5, 8), (5, 8), (4.5, 8), (4, 8), (3.5, 8), (3, 8)]
_NORTH_EAST_KM = [(6, 8), (6.36, 8.36), (6.73, 8.73), (7.09, 9.09), (7.45, 9.45), (7.82, 9.82),
                  (8.18, 10.18), (8.55, 10.55), (8.91, 10.91), (9.27, 11.27), (9.64, 11.64), (10, 12)]
_SOUTH_EAST_KM = [(6, 8), (6.4, 7.7), (6.8, 7.4), (7.2, 7.1), (7.6, 6.8), (8, 6.5), (8.4, 6.2),
                  (8.8, 5.9), (9.2, 5.6), (9.6, 5.3), (10, 5)]
# Road ends are always ground points (docs/PROBLEM.md section 2).
PAPER_ROAD_ENDS_KM = [(3, 8), (10, 5), (10, 12)]

# Instances of one map share its network; replanning rebuilds instances, so the O(n^3) tables are cached.
_TABLE_CACHE: "OrderedDict[str, tuple]" = OrderedDict()
_TABLE_CACHE_SIZE = 8


def polyline_length(points: np.ndarray) -> float:
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


def point_along(polyline: np.ndarray, metres: float) -> np.ndarray:
    """The point `metres` along a polyline from its first point (clamped to its ends)."""
    p = np.asarray(polyline, dtype=float).reshape(-1, 2)
    seg = np.hypot(*np.diff(p, axis=0).T)
    if len(seg) == 0 or metres <= 0:
        return p[0].copy()
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if metres >= cum[-1]:
        return p[-1].copy()
    k = int(np.searchsorted(cum, metres, side="right")) - 1
    f = (metres - cum[k]) / seg[k] if seg[k] > 0 else 0.0
    return p[k] + f * (p[k + 1] - p[k])


@dataclass
class RoadNetwork:
    nodes: np.ndarray  # [n, 2] metres
    edges: list  # list of (i, j)
    lengths: list | None = None  # per edge: metres, or None for "from the shape / straight line"
    shapes: list | None = None  # per edge: [k, 2] interior points from i to j, or None (straight)
    node_ids: list | None = None  # per node: a stable id (the OSM node id of an imported map), or None
    _dist: np.ndarray = field(init=False, repr=False)
    _next: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.nodes = np.asarray(self.nodes, dtype=float).reshape(-1, 2)
        self.edges = [(int(a), int(b)) for a, b in self.edges]
        m = len(self.edges)
        self.lengths = list(self.lengths) if self.lengths is not None else [None] * m
        self.shapes = [None if s is None or len(s) == 0 else np.asarray(s, dtype=float).reshape(-1, 2)
                       for s in (self.shapes if self.shapes is not None else [None] * m)]
        if len(self.lengths) != m or len(self.shapes) != m:
            raise ValueError("lengths and shapes must have one entry per edge")
        if self.node_ids is not None and len(self.node_ids) != len(self.nodes):
            raise ValueError("node_ids must have one entry per node")
        self.edge_lengths = np.array([self._edge_length(k) for k in range(m)], dtype=float)
        self._edge_of = {}
        for k, (a, b) in enumerate(self.edges):
            key = (min(a, b), max(a, b))
            if key not in self._edge_of or self.edge_lengths[k] < self.edge_lengths[self._edge_of[key]]:
                self._edge_of[key] = k
        self._dist, self._next = _cached_all_pairs(self.nodes, self.edges, self.edge_lengths)

    def _edge_length(self, k: int) -> float:
        if self.lengths[k] is not None:
            return float(self.lengths[k])
        return polyline_length(self.edge_polyline_by_index(k))

    @property
    def size(self) -> int:
        return len(self.nodes)

    @property
    def distances(self) -> np.ndarray:
        """[n, n] shortest road distance in metres (inf where disconnected)."""
        return self._dist

    def distance(self, a: int, b: int) -> float:
        return float(self._dist[a, b])

    def path(self, a: int, b: int) -> list:
        """Node sequence of a shortest road path from a to b, both included."""
        if not math.isfinite(self._dist[a, b]):
            raise ValueError(f"road nodes {a} and {b} are not connected")
        out = [a]
        while out[-1] != b:
            out.append(int(self._next[out[-1], b]))
        return out

    # ---- geometry, for drawing and for moving UGVs along the true road ------------------------
    def edge_polyline_by_index(self, k: int) -> np.ndarray:
        a, b = self.edges[k]
        inner = self.shapes[k]
        ends = [self.nodes[a][None, :], self.nodes[b][None, :]]
        return np.concatenate([ends[0], inner, ends[1]]) if inner is not None else np.concatenate(ends)

    def edge_polyline(self, a: int, b: int) -> np.ndarray:
        """[k, 2] points of the (shortest) edge joining road nodes a and b, from a to b."""
        k = self._edge_of.get((min(a, b), max(a, b)))
        if k is None:
            raise ValueError(f"no road edge joins nodes {a} and {b}")
        line = self.edge_polyline_by_index(k)
        return line if self.edges[k][0] == a else line[::-1].copy()

    def path_polyline(self, a: int, b: int) -> np.ndarray:
        """[k, 2] points of the shortest road path from a to b along the true road geometry."""
        nodes = self.path(a, b)
        parts = [self.nodes[a][None, :]]
        for u, v in zip(nodes, nodes[1:]):
            parts.append(self.edge_polyline(u, v)[1:])
        return np.concatenate(parts)

    def node_of_position(self, x: float, y: float, tol: float = 1e-3):
        """Index of the node at (x, y) within tol metres, or None."""
        d = np.hypot(self.nodes[:, 0] - x, self.nodes[:, 1] - y)
        i = int(np.argmin(d))
        return i if d[i] <= tol else None

    def to_dict(self) -> dict:
        edges = [[a, b] if ln is None else [a, b, float(ln)] for (a, b), ln in zip(self.edges, self.lengths)]
        out = {"nodes": [[float(x), float(y)] for x, y in self.nodes], "edges": edges}
        if any(s is not None for s in self.shapes):
            out["shapes"] = [None if s is None else [[float(x), float(y)] for x, y in s] for s in self.shapes]
        if self.node_ids is not None:
            out["node_ids"] = list(self.node_ids)
        return out


def _cached_all_pairs(nodes: np.ndarray, edges: list, lengths: np.ndarray):
    h = hashlib.sha1(nodes.tobytes())
    h.update(np.asarray(edges, dtype=np.int64).tobytes())
    h.update(lengths.tobytes())
    key = h.hexdigest()
    if key in _TABLE_CACHE:
        _TABLE_CACHE.move_to_end(key)
    else:
        _TABLE_CACHE[key] = _all_pairs(len(nodes), edges, lengths)
        if len(_TABLE_CACHE) > _TABLE_CACHE_SIZE:
            _TABLE_CACHE.popitem(last=False)
    dist, nxt = _TABLE_CACHE[key]
    return dist, nxt  # shared by every instance of the network: read, never written


def _all_pairs(n: int, edges: list, lengths: np.ndarray):
    """Floyd-Warshall with next-hop matrix in numpy (maps are contracted to a few hundred junctions)."""
    dist = np.full((n, n), np.inf)
    nxt = np.full((n, n), -1, dtype=np.int64)
    np.fill_diagonal(dist, 0.0)
    for i in range(n):
        nxt[i, i] = i
    for (a, b), w in zip(edges, lengths):
        if w < dist[a, b]:
            dist[a, b] = dist[b, a] = w
            nxt[a, b], nxt[b, a] = b, a
    for k in range(n):
        via = dist[:, k:k + 1] + dist[k:k + 1, :]
        better = via < dist - 1e-9
        dist = np.where(better, via, dist)
        nxt = np.where(better, nxt[:, k:k + 1], nxt)
    return dist, nxt


def paper_road_network() -> RoadNetwork:
    """The 28-node network of the authors' code; node 0 is the junction."""
    nodes_km = [_WEST_KM[0]]
    edges = []
    for road in (_WEST_KM, _NORTH_EAST_KM, _SOUTH_EAST_KM):
        previous = 0  # every road starts at the junction
        for point in road[1:]:
            nodes_km.append(point)
            edges.append((previous, len(nodes_km) - 1))
            previous = len(nodes_km) - 1
    nodes = np.array(nodes_km, dtype=float) * 1000.0
    return RoadNetwork(nodes, edges)
