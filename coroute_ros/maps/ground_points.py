"""Choosing K recharge stops (ground points) spread over a road network: k-medoids on road distance.

Deterministic: the first medoid is the network's road-distance centre, the others are added by
farthest-point traversal, then Voronoi iteration (assign every node to its nearest medoid by road,
move each medoid to the node of its cluster with the least total road distance) until nothing moves.
Ties go to the lower node index.
"""
from __future__ import annotations

import numpy as np

from ..problem.errors import InputError

MAX_ROUNDS = 100


def k_medoids(distances: np.ndarray, k: int) -> list:
    """Indices of k medoids of the finite [n, n] distance matrix, sorted."""
    n = len(distances)
    if not 1 <= k <= n:
        raise InputError("--ground", f"must be between 1 and the number of road nodes ({n}), got {k}")
    d = np.asarray(distances, dtype=float)
    medoids = [int(np.argmin(d.sum(axis=1)))]
    while len(medoids) < k:
        medoids.append(int(np.argmax(d[:, medoids].min(axis=1))))
    for _ in range(MAX_ROUNDS):
        cluster = np.argmin(d[:, medoids], axis=1)
        moved = []
        for c in range(k):
            members = np.flatnonzero(cluster == c)
            moved.append(int(members[np.argmin(d[np.ix_(members, members)].sum(axis=1))]))
        if sorted(moved) == sorted(medoids):
            break
        medoids = moved
    return sorted(medoids)
