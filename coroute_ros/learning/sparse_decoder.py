"""Candidate-restricted decoding (opt-in, `drl:candidates=K`): each step scores only the K
nearest allowed visits and the L nearest allowed landings of every row (by flight time from where
the UAV is), not all 2N actions.

Why it was tried: the dense UAV head works over all N nodes for every row at every step, and a
rollout takes about N steps, so a sample costs O(N^2 d); at U300G60 that was about half of
DRL(1024)'s time. With candidates it is O(N (K + L) d) plus the environment's own [S, N] work. The
candidates' scores are the dense head's (same context, glimpse restricted to the candidate nodes,
same keys and dynamic biases): with every allowed action a candidate they are equal. Measured
(`git show 5eb694b^:docs/RESULTS.md`, large missions) it was no faster end to end on the shared 2-core machine and its
plans were worse, so the planner leaves it off unless asked.
"""
from __future__ import annotations

import math

import torch

from .policy import TIME_SCALE, PolicyCache, uav_bias_features, ugv_bias_features, ugv_ready_h

VISIT_CANDIDATES = 24
LANDING_CANDIDATES = 8


def candidate_scores(policy, cache: PolicyCache, obs: dict, visits: int = VISIT_CANDIDATES,
                     landings: int = LANDING_CANDIDATES):
    """(scores [S, C] with -inf on padding, actions [S, C] in 0..2N-1) for every row of `obs`."""
    mask = obs["mask"]
    s, two_n = mask.shape
    n = two_n // 2
    idx = obs["instance_index"].long()
    cur = obs["cur_node"].long()
    fly = cache.fly_h.reshape(-1, n).index_select(0, idx * n + cur)  # [S, N] hours from here
    cand_v, ok_v = _nearest(fly, mask[:, :n], min(visits, n))
    # landings are at ground points: search only the columns some row may land at
    cols = torch.nonzero(mask[:, n:].any(0), as_tuple=True)[0]
    if cols.numel() == 0:
        cols = torch.zeros(1, dtype=torch.long, device=mask.device)
    cand_l, ok_l = _nearest(fly.index_select(1, cols), mask[:, n:].index_select(1, cols), min(landings, len(cols)))
    cand_l = cols[cand_l]
    nodes = torch.cat([cand_v, cand_l], 1)  # [S, C]
    actions = torch.cat([cand_v, cand_l + n], 1)
    ok = torch.cat([ok_v, ok_l], 1)
    done = ~ok.any(1)  # finished rows: action 0, as the dense head gives them
    ok[:, 0] |= done
    actions[:, 0] = torch.where(done, 0, actions[:, 0])
    # a ground point may be both a visit and a landing candidate: the glimpse sees each node once
    dup = (cand_l[:, :, None] == cand_v[:, None, :]) & ok_v[:, None, :]
    seen = torch.cat([ok_v, ok_l & ~dup.any(2)], 1)
    seen[:, 0] |= done
    scores = _uav_scores(policy, cache, obs, idx, cur, nodes, actions < n, seen, fly.gather(1, nodes))
    scores = scores.masked_fill(~ok, float("-inf"))
    ugv_rows = obs["phase"] != 0
    if bool(ugv_rows.any()):
        rows = ugv_rows.nonzero(as_tuple=True)[0]
        score, cand = policy._ugv_logits(cache, obs, idx, rows)  # [r, L] over its landing points
        score = score.masked_fill(~mask[rows].gather(1, cand + n), float("-inf"))
        width = cand.shape[1]
        scores[rows] = float("-inf")
        scores[rows, :width] = score
        actions[rows, :width] = cand + n
    return scores, actions


def _glimpse_one_instance(cache: PolicyCache, q, nodes, seen):
    """Multi-head glimpse of every row's query over its candidate nodes, for a one-instance cache:
    compatibilities against all N nodes by one matmul per head (BLAS, no [S, C, d] gather), then
    the candidates' columns, a softmax over them, and the weighted values by a second matmul."""
    _, heads, n, dk = cache.glimpse_k.shape
    s = q.shape[0]
    qh = q.view(s, heads, dk).transpose(0, 1)  # [H, S, dk]
    compat = torch.bmm(qh, cache.glimpse_k[0].transpose(1, 2))  # [H, S, N]
    at = nodes[None].expand(heads, -1, -1)  # [H, S, C]
    picked = compat.gather(2, at) / math.sqrt(dk)
    weight = torch.softmax(picked.masked_fill(~seen[None], float("-inf")), dim=2)
    dense = torch.zeros_like(compat).scatter_add_(2, at, weight)  # duplicates were masked to 0
    return torch.bmm(dense, cache.glimpse_v[0]).transpose(0, 1).reshape(s, heads * dk)


def _node_major(cache: PolicyCache):
    """Glimpse keys and values as [B * N, d] rows (node-major), built once per cache."""
    if getattr(cache, "_node_major", None) is None:
        b, h, n, dk = cache.glimpse_k.shape
        cache._node_major = tuple(t.permute(0, 2, 1, 3).reshape(b * n, h * dk).contiguous()
                                  for t in (cache.glimpse_k, cache.glimpse_v))
    return cache._node_major


def _nearest(key: torch.Tensor, allowed: torch.Tensor, k: int):
    """The k allowed columns of smallest key per row, and which of them are real."""
    values, cols = torch.where(allowed, key, float("inf")).topk(k, dim=1, largest=False)
    return cols, torch.isfinite(values)


def _uav_scores(policy, cache, obs, idx, cur, nodes, is_visit, seen, fly_h):
    """The dense head's UAV scores (policy._uav_logits) at the candidate actions only."""
    d, heads = policy.d, policy.heads
    dk = d // heads
    dtype = cache.h.dtype
    s, c = nodes.shape
    n = obs["mask"].shape[1] // 2
    visited = obs["visited"].to(dtype)
    fuel = obs["fuel"].to(dtype).unsqueeze(-1)
    clock = obs["clock"].to(dtype).unsqueeze(-1) * TIME_SCALE
    if cache.all_valid:
        vis_valid = visited
        count = torch.full((s, 1), float(n), dtype=dtype, device=visited.device)
        open_ = 1.0 - visited
    else:
        valid = cache.node_valid[idx]
        vis_valid = visited * valid
        count = valid.sum(1, keepdim=True).clamp(min=1).to(dtype)
        open_ = valid.to(dtype) - vis_valid
    open_count = open_.sum(1, keepdim=True).clamp(min=1)
    b = cache.batch
    if b == 1:
        open_q = (open_ @ cache.open_q[0]) / open_count
        graph_q = cache.graph_q.expand(s, d)
    else:
        open_q = torch.einsum("sn,snd->sd", open_, cache.open_q[idx]) / open_count
        graph_q = cache.graph_q[idx]
    frac = vis_valid.sum(1, keepdim=True) / count
    q = graph_q + open_q + cache.cur_q[idx, cur] + torch.cat([frac, fuel, clock], 1) @ cache.vec_q
    if b == 1:
        g = _glimpse_one_instance(cache, q, nodes, seen)
    else:
        flat = (idx[:, None] * n + nodes).reshape(-1)
        gk, gv = _node_major(cache)
        gk = gk.index_select(0, flat).view(s, c, heads, dk)
        gv = gv.index_select(0, flat).view(s, c, heads, dk)
        compat = (gk * q.view(s, 1, heads, dk)).sum(-1) / math.sqrt(dk)  # [S, C, H]
        weight = torch.softmax(compat.masked_fill(~seen[:, :, None], float("-inf")), dim=1)
        g = (weight[..., None] * gv).sum(1).reshape(s, d)
    actions = torch.where(is_visit, nodes, nodes + n)
    keys = cache.logit_k.reshape(b * 2 * n, d).index_select(0, (idx[:, None] * 2 * n + actions).reshape(-1))
    logits = torch.bmm(keys.view(s, c, d), g[:, :, None]).squeeze(-1) / math.sqrt(d)
    if policy.dynamic and cache.fly_h is not None:
        logits = logits + _bias(policy, cache, obs, idx, fuel, nodes, is_visit, fly_h)
    return policy.clip * torch.tanh(logits)


def _bias(policy, cache, obs, idx, fuel, nodes, is_visit, fly):
    """policy._add_uav_bias's features and MLP, at the candidates ([S, C])."""
    fuel_after = fuel - fly / cache.endurance_h[idx][:, None]
    f = uav_bias_features(fly, fuel_after, cache.home_f[idx[:, None], nodes])
    extra = policy.node_bias_vehicle(cache.vehicle)[idx][:, None, :] if policy.vehicle_aware else None
    if policy.ugv_aware:
        ready = ugv_ready_h(cache, obs, idx).gather(1, nodes)
        ugv = policy.node_bias_ugv(ugv_bias_features(obs["clock"].to(fly.dtype)[:, None], fly, ready))
        extra = ugv if extra is None else ugv + extra
    out = policy._bias(policy.node_bias, f, extra)  # [S, C, 2]
    return torch.where(is_visit, out[..., 0], out[..., 1])
