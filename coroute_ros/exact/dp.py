"""Shortest path over states (visited set S, ground point g where the last recharge ended).

A move is one sortie and the recharge that ends it: from (S, g) fly the open tasks T to ground point
h, giving (S | T | bit(h), h) at cost[g, h, T]. Moves that visit nothing new and stay in S
(relocations) are closed over within S before S pushes on, so masks can be settled in increasing
order: every other move strictly grows S.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Move:
    take_off: int  # ground index
    landing: int  # ground index
    tasks: int  # bitmask flown over on the way


@dataclass
class DpResult:
    value: float
    moves: list  # of Move, in order


def solve(cost: np.ndarray, ground_bit: np.ndarray, first: np.ndarray | None, start: int) -> DpResult:
    """cost: [G, G, 2^m]; first: [G, 2^m] cost of the very first move (from `start`), or None when
    the first move costs like any other. Returns the cheapest sequence of moves covering every bit."""
    G, _, size = cost.shape
    full = size - 1
    masks = np.arange(size)
    val = np.full((size, G), np.inf)
    # how each state was reached: by a move from (from_mask, from_g) over tasks, or a relocation
    from_mask = np.full((size, G), -1, dtype=np.int64)
    from_g = np.full((size, G), -1, dtype=np.int64)
    via_tasks = np.zeros((size, G), dtype=np.int64)
    relocated_from = np.full((size, G), -1, dtype=np.int64)
    first_moves = {}
    if first is None:
        val[0, start] = 0.0
    else:
        for h in range(G):
            ok = (masks & ground_bit[h]) == 0
            new = masks[ok] | ground_bit[h]
            better = first[h, ok] < val[new, h]
            val[new[better], h] = first[h, ok][better]
            for t, s in zip(masks[ok][better], new[better]):
                first_moves[(int(s), h)] = int(t)
    relocation = cost[:, :, 0].copy()
    np.fill_diagonal(relocation, np.inf)
    for S in range(size):
        row = val[S]
        if not np.isfinite(row).any():
            continue
        inside = (ground_bit & ~S) == 0  # landing there keeps the state's visited set
        hop = np.where(inside[None, :], relocation, np.inf)
        for _ in range(G - 1):  # Bellman-Ford over relocations: paths of at most G-1 hops
            cand = row[:, None] + hop
            g_best = cand.argmin(axis=0)
            best = cand[g_best, np.arange(G)]
            improve = best < row - 1e-9
            if not improve.any():
                break
            row[improve] = best[improve]
            relocated_from[S, improve] = g_best[improve]
        if S == full:
            continue
        tasks = masks[(masks & S) == 0]
        live = np.flatnonzero(np.isfinite(row))
        cand = row[live, None, None] + cost[live][:, :, tasks]  # [live, G, k]
        g_pick = cand.argmin(axis=0)  # [G, k]
        best = np.take_along_axis(cand, g_pick[None], axis=0)[0]
        new = S | tasks[None, :] | ground_bit[:, None]  # [G, k]
        best[new == S] = np.inf  # a relocation, already closed over
        h_idx = np.broadcast_to(np.arange(G)[:, None], new.shape)
        better = best < val[new, h_idx]
        nb, hb = new[better], h_idx[better]
        val[nb, hb] = best[better]
        from_mask[nb, hb] = S
        from_g[nb, hb] = live[g_pick[better]]
        via_tasks[nb, hb] = np.broadcast_to(tasks[None, :], new.shape)[better]
        relocated_from[nb, hb] = -1
    h = int(np.argmin(val[full]))
    value = float(val[full, h])
    if not np.isfinite(value):
        return DpResult(value, [])
    moves, S = [], full
    while True:
        if relocated_from[S, h] >= 0:
            g = int(relocated_from[S, h])
            moves.append(Move(g, h, 0))
            h = g
            continue
        if from_mask[S, h] < 0:
            if first is not None:
                moves.append(Move(start, h, first_moves[(S, h)]))
            break
        moves.append(Move(int(from_g[S, h]), h, int(via_tasks[S, h])))
        S, h = int(from_mask[S, h]), int(from_g[S, h])
    return DpResult(value, moves[::-1])
