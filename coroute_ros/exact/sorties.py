"""Shortest sorties by Held-Karp: for every take-off ground point g, set T of open tasks and landing
ground point h, the shortest straight-line flight g -> (T in the best order) -> h.

Tasks are numbered by bit over the open task points only (the depot is visited at time 0), so the
tables have 2^open entries per (g, h) pair.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem.instance import Instance


@dataclass
class SortieTable:
    open_tasks: np.ndarray  # [m] task index of each bit
    ground: np.ndarray  # [G] task index of each ground point (landing and take-off points)
    ground_bit: np.ndarray  # [G] bitmask of the ground point among the open tasks, 0 if already visited
    length: np.ndarray  # [G, G, 2^m] metres: g -> T -> h; inf where T holds h's own bit
    _paths: np.ndarray  # [G, 2^m, m] Held-Karp: from g through exactly T, ending at bit `last`
    _fly: np.ndarray  # [m + G, m + G] distances, open tasks first, then ground points

    @property
    def bits(self) -> int:
        return len(self.open_tasks)

    def order(self, g: int, h: int, mask: int) -> list:
        """Task indices of the shortest sortie g -> mask -> h, in flying order."""
        m = self.bits
        out = []
        target = m + h  # row of the landing point in _fly
        while mask:
            members = [b for b in range(m) if mask >> b & 1]
            costs = [self._paths[g, mask, b] + self._fly[b, target] for b in members]
            last = members[int(np.argmin(costs))]
            out.append(int(self.open_tasks[last]))
            mask &= ~(1 << last)
            target = last
        return out[::-1]


def build_sortie_table(inst: Instance, visited: set) -> SortieTable:
    n = len(inst.tasks)
    open_tasks = np.array([i for i in range(n) if inst.tasks[i].id not in visited], dtype=np.int64)
    ground = inst.ground_indices.astype(np.int64)
    m, G = len(open_tasks), len(ground)
    bit_of = {int(t): b for b, t in enumerate(open_tasks)}
    ground_bit = np.array([1 << bit_of[int(t)] if int(t) in bit_of else 0 for t in ground], dtype=np.int64)
    rows = np.concatenate([open_tasks, ground])
    fly = inst.flight_distances[np.ix_(rows, rows)]
    d_tt = fly[:m, :m]
    d_gt = fly[m:, :m]  # [G, m]
    size = 1 << m
    paths = np.full((G, size, m), np.inf)
    for b in range(m):
        paths[:, 1 << b, b] = d_gt[:, b]
    for mask in range(1, size):
        here = paths[:, mask, :]  # [G, m]
        if not np.isfinite(here).any():
            continue
        step = (here[:, :, None] + d_tt[None, :, :]).min(axis=1)  # [G, m]: ... -> next bit
        for b in range(m):
            if not mask >> b & 1:
                nxt = mask | 1 << b
                np.minimum(paths[:, nxt, b], step[:, b], out=paths[:, nxt, b])
    d_tg = fly[:m, m:]  # [m, G]
    length = np.empty((G, G, size))
    length[:, :, 0] = fly[m:, m:]
    if m:
        length[:, :, 1:] = (paths[:, 1:, :, None] + d_tg[None, None, :, :]).min(axis=2).transpose(0, 2, 1)
    # Flying over the landing point before landing there is never shorter than landing directly.
    masks = np.arange(size)
    for h in range(G):
        if ground_bit[h]:
            length[:, h, (masks & ground_bit[h]) != 0] = np.inf
    return SortieTable(open_tasks, ground, ground_bit, length, paths, fly)
