"""Road network: nodes, undirected edges, all-pairs shortest road distances and paths."""
from __future__ import annotations

import math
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


@dataclass
class RoadNetwork:
    nodes: np.ndarray  # [n, 2] metres
    edges: list  # list of (i, j)
    _dist: np.ndarray = field(init=False, repr=False)
    _next: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.nodes = np.asarray(self.nodes, dtype=float).reshape(-1, 2)
        self.edges = [(int(a), int(b)) for a, b in self.edges]
        self._dist, self._next = _all_pairs(self.nodes, self.edges)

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

    def node_of_position(self, x: float, y: float, tol: float = 1e-3):
        """Index of the node at (x, y) within tol metres, or None."""
        d = np.hypot(self.nodes[:, 0] - x, self.nodes[:, 1] - y)
        i = int(np.argmin(d))
        return i if d[i] <= tol else None

    def to_dict(self) -> dict:
        return {"nodes": [[float(x), float(y)] for x, y in self.nodes],
                "edges": [[a, b] for a, b in self.edges]}


def _all_pairs(nodes: np.ndarray, edges: list):
    """Floyd-Warshall with next-hop matrix; networks are tens of nodes, so O(n^3) numpy is fine."""
    n = len(nodes)
    dist = np.full((n, n), np.inf)
    nxt = np.full((n, n), -1, dtype=np.int64)
    np.fill_diagonal(dist, 0.0)
    for i in range(n):
        nxt[i, i] = i
    for a, b in edges:
        w = float(np.hypot(*(nodes[a] - nodes[b])))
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
