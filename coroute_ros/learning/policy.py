"""The paper's encoder-decoder routing policy (Mondal et al., section 4.1), in torch.

Encoder: a linear embedding of (x, y, is_ground), then L=3 attention layers (8-head MHA, residual,
batch norm, feed-forward 512, batch norm), d=128. Padded nodes are masked out of attention and
out of the batch-norm statistics.

Decoder, UAV phase (paper eqs. for the UAV context): context = mean over nodes of
Cat(h_i, visited_i) W_g + Cat(h_cur, fuel) W_c, plus (our extras) a projection of the mean
embedding of the still-unvisited nodes and of the agent's clock; an 8-head glimpse over the
node embeddings; single-head compatibility with tanh clipping C=10 against two key sets, one for
"visit node i" (actions 0..N-1) and one for "recharge at ground node i" (actions N..2N-1,
keys = visit keys + a learned projection, i.e. a learned offset per node).

Decoder, UGV phase (paper eqs. for the UGV context): per landing node i of the UGV's assigned
UAVs, h_lt = LeakyReLU(LandingTime_i W_lt), h_t = ReLU(CurrentTime W_t), h_time = h_lt + h_t,
h_c_i = ReLU(Cat(h_i, h_time) W_c); the score of node i is h_c_i "cross-multiplied" with the
node embedding (a scaled dot product with a projection of h_i), tanh-clipped like the UAV's.
We add the wait (landing time - UGV clock) as a third time feature.

Dynamic biases (ours, `dynamic=True`): small zero-initialised MLPs add to each allowed action's
score a term from features the attention does not see cheaply: flight time to node i, battery
left after the leg, battery needed to get home from i, and, for landings, when the nearest UGV
can be at i (wait) and when the recharge could start; for a UGV, drive time to each landing
point and the waits on either side. Zero-initialised, so weights trained without them load
unchanged (`load_compatible`).

Caching: `encode(batch)` runs once per instance and returns a `PolicyCache` with every per-instance tensor the
decoder needs (node embeddings, glimpse keys/values, logit keys, the UGV head's node projections, the graph
mean, the flight/road time tables; the linear context and query projections are folded into these per-instance
tensors, see PolicyCache). `logits(cache, obs)` treats the S = B * samples rows of the observation as queries
indexed by `obs["instance_index"]`: when rows are grouped as row r -> instance r // samples (what
`CorouteEnv.reset(batch, samples)` produces) the attention is a batched matmul over [B, samples, ...] views
and no cache tensor is copied per sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn as nn
import torch.nn.functional as F

from .bool_ops import additive_mask, any_rows
from .vehicle_features import VEHICLE_FEATURES

# UGV time features are in hours; missions run up to ~15 h, so scale them down a little.
TIME_SCALE = 0.1
HOUR_S = 3600.0
FAR_H = 1000.0  # "unreachable" road / flight times, hours
BIAS_TABLE_MOST = 1 << 24  # elements of the inference-time UAV bias table (64 MB of float32), else none


def _bias_mlp(k: int, out: int, hidden: int = 16) -> nn.Sequential:
    mlp = nn.Sequential(nn.Linear(k, hidden), nn.ReLU(), nn.Linear(hidden, out))
    nn.init.zeros_(mlp[2].weight)
    nn.init.zeros_(mlp[2].bias)
    return mlp


class MaskedBatchNorm(nn.Module):
    """BatchNorm1d over the valid nodes only (padding neither enters statistics nor changes)."""

    def __init__(self, d: int):
        super().__init__()
        self.bn = nn.BatchNorm1d(d)

    def forward(self, h: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        if bool(valid.all()):
            b, n, d = h.shape
            return self.bn(h.reshape(b * n, d)).reshape(b, n, d)
        out = torch.zeros_like(h)
        out[valid] = self.bn(h[valid])
        return out


class EncoderLayer(nn.Module):
    def __init__(self, d: int, heads: int, ff: int):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(d, 3 * d, bias=False)
        self.out = nn.Linear(d, d, bias=False)
        self.bn1 = MaskedBatchNorm(d)
        self.ff = nn.Sequential(nn.Linear(d, ff), nn.ReLU(), nn.Linear(ff, d))
        self.bn2 = MaskedBatchNorm(d)

    def forward(self, h, valid, attn_mask):
        b, n, d = h.shape
        q, k, v = self.qkv(h).view(b, n, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        z = F.scaled_dot_product_attention(q, k, v, attn_mask=attn_mask)  # [b, H, n, dk]
        z = self.out(z.transpose(1, 2).reshape(b, n, d))
        h = self.bn1(h + z, valid)
        return self.bn2(h + self.ff(h), valid)


@dataclass
class PolicyCache:
    """Per-instance decoder inputs, computed once by `CoroutePolicy.encode`.

    The UAV context and the glimpse query are linear in (graph mean, visited fraction, unvisited
    mean, current-node embedding, fuel, clock), so the projections W_q W_* are applied to the
    node embeddings here, once per instance, instead of to every sample's context at every step;
    likewise the glimpse output and logit query projections are folded into the logit keys.
    The result equals the unfused computation (same parameters, same gradients)."""

    h: torch.Tensor  # [B, N, d] final node embeddings (zeros on padding)
    node_valid: torch.Tensor  # [B, N]
    graph_q: torch.Tensor  # [B, d] W_q (mean_i h_i W_g + b_g)
    open_q: torch.Tensor  # [B, N, d] W_q W_open h_i (averaged over unvisited nodes per sample)
    cur_q: torch.Tensor  # [B, N, d] W_q W_c h_i (taken at the current node)
    vec_q: torch.Tensor  # [3, d] W_q applied to the visited-fraction, fuel and clock weights
    glimpse_k: torch.Tensor  # [B, H, N, dk]
    glimpse_v: torch.Tensor  # [B, H, N, dk]
    logit_k: torch.Tensor  # [B, 2N, d] visit keys then recharge keys, times W_lq W_go
    ugv_node: torch.Tensor  # [B, N, d] h_i part of Cat(h_i, h_time) W_c
    ugv_k: torch.Tensor  # [B, N, d] keys the UGV context is multiplied with
    all_valid: bool = False  # no padded nodes in the batch
    fly_h: torch.Tensor | None = None  # [B, N, N] flight time, hours (dynamic features)
    road_h: torch.Tensor | None = None  # [B, N, N] UGV road time between ground points, hours
    home_f: torch.Tensor | None = None  # [B, N] battery fraction to the nearest ground point
    endurance_h: torch.Tensor | None = None  # [B] hours of flight on a full battery
    vehicle: torch.Tensor | None = None  # [B, K] vehicle features (vehicle-aware models only)
    road_from_h: torch.Tensor | None = None  # [B, N+V, N] road time from any UGV position (ugv-aware models)
    # [B, N, N, hidden] the UAV bias's hidden layer before its battery input, per (current node, node):
    # inference only (see CoroutePolicy._bias_static_table)
    bias_static: torch.Tensor | None = None

    @property
    def batch(self) -> int:
        return self.h.shape[0]


class CoroutePolicy(nn.Module):
    def __init__(self, d: int = 128, heads: int = 8, layers: int = 3, ff: int = 512, clip: float = 10.0,
                 time_dim: int = 32, dynamic: bool = True, vehicle_aware: bool = False, ugv_aware: bool = False):
        super().__init__()
        self.config = dict(d=d, heads=heads, layers=layers, ff=ff, clip=clip, time_dim=time_dim, dynamic=dynamic)
        if vehicle_aware:  # only then in the config, so older models' configs stay as they were
            self.config["vehicle_aware"] = True
        if ugv_aware:
            self.config["ugv_aware"] = True
        self.d, self.heads, self.clip = d, heads, clip
        self.embed = nn.Linear(3, d)
        self.layers = nn.ModuleList(EncoderLayer(d, heads, ff) for _ in range(layers))
        # UAV context
        self.w_graph = nn.Linear(d + 1, d)  # Cat(h_i, visited_i) W_g, averaged over nodes
        self.w_open = nn.Linear(d, d, bias=False)  # extra: mean embedding of unvisited nodes
        self.w_cur = nn.Linear(d + 1, d, bias=False)  # Cat(h_cur, fuel) W_c
        self.w_clock = nn.Linear(1, d, bias=False)  # extra: the UAV's clock
        # glimpse and compatibility
        self.glimpse_kv = nn.Linear(d, 2 * d, bias=False)
        self.glimpse_q = nn.Linear(d, d, bias=False)
        self.glimpse_out = nn.Linear(d, d, bias=False)
        self.logit_q = nn.Linear(d, d, bias=False)
        self.logit_k = nn.Linear(d, d, bias=False)
        self.recharge_offset = nn.Linear(d, d, bias=False)  # recharge keys = visit keys + offset
        # UGV context
        self.w_lt = nn.Linear(2, time_dim)  # (landing time, wait) -> LeakyReLU
        self.w_t = nn.Linear(1, time_dim)  # UGV clock -> ReLU
        self.w_c_node = nn.Linear(d, d)
        self.w_c_time = nn.Linear(time_dim, d, bias=False)
        self.ugv_key = nn.Linear(d, d, bias=False)
        # extra (ours): per-action biases from dynamic features the attention cannot see cheaply:
        # flight time, fuel left after the leg, the way home, and, for landings, when the nearest
        # UGV can be there (wait). Zero-initialised, so a model trained without them is unchanged.
        self.dynamic = dynamic
        # extra (ours, `vehicle_aware`): the vehicle features of learning/vehicle_features.py (0 for the paper's
        # vehicles) added to every node's input embedding and fed to the dynamic biases. All their
        # weights start at zero, so a warm start from a model without them is that model exactly.
        self.vehicle_aware = vehicle_aware
        if vehicle_aware:
            self.vehicle_embed = nn.Linear(len(VEHICLE_FEATURES), d, bias=False)
            nn.init.zeros_(self.vehicle_embed.weight)
        if dynamic:
            self.node_bias = _bias_mlp(5, 2)  # -> (visit i, recharge at i)
            self.ugv_bias = _bias_mlp(3, 1)
            if vehicle_aware:  # the vehicle features' share of the bias MLPs' hidden layers
                self.node_bias_vehicle = nn.Linear(len(VEHICLE_FEATURES), self.node_bias[0].out_features, bias=False)
                self.ugv_bias_vehicle = nn.Linear(len(VEHICLE_FEATURES), self.ugv_bias[0].out_features, bias=False)
                nn.init.zeros_(self.node_bias_vehicle.weight)
                nn.init.zeros_(self.ugv_bias_vehicle.weight)
        # extra (ours, `ugv_aware`): when a UGV could be at each node (ugv_ready_h) as two more
        # inputs of the UAV bias MLP's hidden layer: the UAV's wait there and the delay until a recharge
        # there could start. Zero-initialised like the vehicle inputs.
        self.ugv_aware = ugv_aware and dynamic
        if self.ugv_aware:
            self.node_bias_ugv = nn.Linear(2, self.node_bias[0].out_features, bias=False)
            nn.init.zeros_(self.node_bias_ugv.weight)
        self.encode_calls = 0  # instances encoded so far (tests check the cache is shared)

    # ---- encoder ------------------------------------------------------------------------------
    def encode(self, batch) -> PolicyCache:
        coords = batch.coords.to(self.embed.weight.dtype)
        valid = batch.node_valid
        self.encode_calls += int(coords.shape[0])
        x = torch.cat([coords, batch.is_ground.to(coords.dtype).unsqueeze(-1)], dim=-1)
        h = self.embed(x)
        vehicle = None
        if self.vehicle_aware:
            vehicle = _vehicle_of(batch, coords)
            h = h + self.vehicle_embed(vehicle).unsqueeze(1)
        attn_mask = None if bool(valid.all()) else valid[:, None, None, :]
        for layer in self.layers:
            h = layer(h, valid, attn_mask)
        h = h * valid.unsqueeze(-1)
        cache = self.precompute(h, valid)
        cache.vehicle = vehicle
        if self.dynamic and hasattr(batch, "fly_time") and hasattr(batch, "road_time"):
            n = h.shape[1]
            cache.fly_h = (batch.fly_time.to(h.dtype) / HOUR_S).clamp(max=FAR_H)
            cache.road_h = (batch.road_time[:, :n, :].to(h.dtype) / HOUR_S).clamp(max=FAR_H)
            if self.ugv_aware:  # with the UGVs' start rows N.. N+V-1
                cache.road_from_h = (batch.road_time.to(h.dtype) / HOUR_S).clamp(max=FAR_H)
            cache.home_f = (batch.home_energy / batch.usable_j[:, None]).to(h.dtype).clamp(max=FAR_H)
            # power = energy / flight time over real legs; endurance = battery / power
            leg = (batch.fly_time > 0) & (batch.energy < 1e17) & valid[:, :, None] & valid[:, None, :]
            power = (batch.energy * leg).sum((1, 2)) / (batch.fly_time * leg).sum((1, 2)).clamp(min=1e-9)
            cache.endurance_h = (batch.usable_j / power.clamp(min=1e-9) / HOUR_S).to(h.dtype).clamp(1e-3, FAR_H)
            if (not torch.is_grad_enabled() and not self.ugv_aware
                    and cache.fly_h.numel() * self.node_bias[0].out_features <= BIAS_TABLE_MOST):
                cache.bias_static = self._bias_static_table(cache)
        return cache

    def _bias_static_table(self, cache) -> torch.Tensor:
        """[B, N, N, hidden]: the UAV bias MLP's first layer (plus the vehicle features' share) for a
        UAV at node c flying to node i with an empty battery. The battery after the leg is
        fuel - fly / endurance, linear in the UAV's fuel, so a step only adds fuel x W_fuel to the K
        allowed entries of this table. Its clamp never acts there: the mask only allows legs the
        battery can fly, so -fly / endurance lies in [-1, 0] and the battery after in [0, 1].
        Inference only: a step then skips building the features and the first matmul (measured at
        U150G50 4-3, one thread: the bias 1.08 -> 0.87 s)."""
        fly = cache.fly_h  # [B, N, N] hours
        home = cache.home_f[:, None, :].expand_as(fly)
        f = uav_bias_features(fly, -fly / cache.endurance_h[:, None, None], home)  # the same features, fuel 0
        table = self.node_bias[0](f)
        if self.vehicle_aware:
            table = table + self.node_bias_vehicle(cache.vehicle)[:, None, None, :].to(table.dtype)
        return table.contiguous()

    def precompute(self, h, valid) -> PolicyCache:
        b, n, d = h.shape
        count = valid.sum(1, keepdim=True).clamp(min=1).to(h.dtype)
        mean_h = h.sum(1) / count
        wq = self.glimpse_q.weight  # [d, d]: q = ctx wq^T
        graph = mean_h @ self.w_graph.weight[:, :d].T + self.w_graph.bias
        graph_q = graph @ wq.T
        open_q = h @ (wq @ self.w_open.weight).T
        cur_q = h @ (wq @ self.w_cur.weight[:, :d]).T
        vec_q = torch.stack([self.w_graph.weight[:, d], self.w_cur.weight[:, d], self.w_clock.weight[:, 0]]) @ wq.T
        gk, gv = self.glimpse_kv(h).view(b, n, 2, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        kv = self.logit_k(h)
        keys = torch.cat([kv, kv + self.recharge_offset(h)], dim=1)
        logit_k = keys @ (self.logit_q.weight @ self.glimpse_out.weight)
        return PolicyCache(h, valid, graph_q, open_q, cur_q, vec_q, gk.contiguous(), gv.contiguous(), logit_k,
                           self.w_c_node(h), self.ugv_key(h), bool(valid.all()))

    # ---- decoder ------------------------------------------------------------------------------
    def logits(self, cache: PolicyCache, obs: dict, samples: int | None = None) -> torch.Tensor:
        """Masked action scores [S, 2N] (-inf where infeasible) for every row of `obs`.

        The UAV head runs on all rows at once (batched over [B, samples] when rows are grouped by
        instance, so no cache tensor is gathered per sample); the UGV head runs only on UGV-phase
        rows and only on their few candidate landing points, and overwrites those rows."""
        mask = obs["mask"]
        s, two_n = mask.shape
        n = two_n // 2
        b = cache.batch
        idx = obs["instance_index"]
        if samples is None:
            samples = s // b if s % b == 0 else 0
        grouped = samples > 0 and b * samples == s and _is_grouped(idx, samples)
        ugv_rows = obs["phase"] != 0
        out = self._uav_logits(cache, obs, idx, grouped, samples)
        if bool(ugv_rows.any()):
            rows = ugv_rows.nonzero(as_tuple=True)[0]
            score, cand = self._ugv_logits(cache, obs, idx, rows)
            # a UGV's actions are "recharge at landing point i" (N + i); its other entries are masked
            out = out.index_put((rows[:, None].expand_as(cand), cand + n), score)
        out = out + additive_mask(mask, out.dtype)  # -inf where not allowed (out is finite: tanh-clipped)
        # rows with nothing to do (finished): a harmless finite score on action 0
        empty = ~any_rows(mask)
        if bool(empty.any()):
            out = out.masked_fill(empty[:, None] & (torch.arange(two_n, device=out.device) == 0), 0.0)
        return out

    def _uav_logits(self, cache, obs, idx, grouped, samples):
        """UAV scores [S, 2N] for every row (UGV rows are overwritten by the caller)."""
        d, hds = self.d, self.heads
        dk = d // hds
        mask = obs["mask"]
        visited = obs["visited"].to(cache.h.dtype)
        cur = obs["cur_node"].long()
        fuel = obs["fuel"].to(cache.h.dtype).unsqueeze(-1)
        clock = obs["clock"].to(cache.h.dtype).unsqueeze(-1) * TIME_SCALE
        ridx = idx.long()
        s = mask.shape[0]
        n = mask.shape[1] // 2
        node_ok = mask[:, :n] | mask[:, n:]
        if cache.all_valid:  # no padding: skip the per-row validity tables
            vis_valid = visited
            count = torch.full((s, 1), float(n), dtype=visited.dtype, device=visited.device)
            open_ = 1.0 - visited
            node_ok = node_ok | ~any_rows(node_ok, keepdim=True)
        else:
            valid = cache.node_valid[ridx]  # [s, N] bool (small)
            vis_valid = visited * valid
            count = valid.sum(1, keepdim=True).clamp(min=1).to(visited.dtype)
            open_ = valid.to(visited.dtype) - vis_valid
            node_ok = torch.where(any_rows(node_ok, keepdim=True), node_ok, valid)
        open_count = open_.sum(1, keepdim=True).clamp(min=1)
        if grouped:
            b = cache.batch
            # mean over unvisited nodes, projected: [B, samples, N] @ [B, N, d]
            open_q = torch.bmm(open_.view(b, samples, n), cache.open_q).view(s, d) / open_count
            graph_q = cache.graph_q.repeat_interleave(samples, 0)
        else:
            open_q = torch.einsum("sn,snd->sd", open_, cache.open_q[ridx]) / open_count
            graph_q = cache.graph_q[ridx]
        frac = vis_valid.sum(1, keepdim=True) / count
        q = (graph_q + open_q + cache.cur_q[ridx, cur]
             + torch.cat([frac, fuel, clock], 1) @ cache.vec_q)  # [s, d] = W_q ctx
        if grouped:
            b = cache.batch
            qh = q.view(b, samples, hds, dk).transpose(1, 2)  # [B, H, samples, dk]
            # an additive mask (0 / -inf): the kernel would build it from a bool one at every call
            am = additive_mask(node_ok, q.dtype).view(b, samples, n).unsqueeze(1)  # [B, 1, samples, N]
            g = F.scaled_dot_product_attention(qh, cache.glimpse_k, cache.glimpse_v, attn_mask=am)
            g = g.transpose(1, 2).reshape(b, samples, d)
            logits = torch.bmm(g, cache.logit_k.transpose(1, 2)).view(s, 2 * n)
        else:
            qh = q.view(s, hds, 1, dk)
            g = F.scaled_dot_product_attention(qh, cache.glimpse_k[ridx], cache.glimpse_v[ridx],
                                               attn_mask=additive_mask(node_ok, q.dtype)[:, None, None, :])
            logits = torch.einsum("sd,snd->sn", g.reshape(s, d), cache.logit_k[ridx])
        logits = logits / math.sqrt(d)
        if self.dynamic and cache.fly_h is not None:
            logits = self._add_uav_bias(logits, cache, obs, ridx, cur, fuel, n)
        return self.clip * torch.tanh(logits)

    def _add_uav_bias(self, logits, cache, obs, ridx, cur, fuel, n):
        """`logits` [s, 2N] plus the additive scores from dynamic per-node features (see __init__),
        in place.

        Computed and added only where a UAV action on node i is allowed (elsewhere the score is
        masked): the work follows the number K of allowed actions, not S x N. The flight times are
        whole rows of the instance's table (index_select), and the K allowed entries are taken from
        them by one flat index: much cheaper than gathering K scattered (row, node) pairs from the
        [B, N, N] tables. Adding at the K entries (index_add_) rather than a dense bias tensor saves
        a zero fill, a transposed copy and an add over [s, 2N] at every step; the sums are the same."""
        mask = obs["mask"]
        allowed = (mask[:, :n] | mask[:, n:]) & (obs["phase"] == 0).unsqueeze(1)
        at = allowed.view(-1).nonzero().squeeze(1)  # [K] flat (row, node) entries
        if at.numel() == 0:
            return logits
        row = at // n
        if cache.bias_static is not None:  # inference: the table's entries plus the battery's share
            entry = ((ridx * n + cur) * n).index_select(0, row) + (at - row * n)
            hidden = cache.bias_static.view(-1, cache.bias_static.shape[-1]).index_select(0, entry)
            hidden.addcmul_(fuel.view(-1).index_select(0, row)[:, None], self.node_bias[0].weight[:, 1])
            out = self.node_bias[2](hidden.relu_())
            return self._put_uav_bias(logits, at, row, n, out)
        fly = cache.fly_h.reshape(-1, n).index_select(0, ridx * n + cur).view(-1).index_select(0, at)  # hours
        inst = ridx.index_select(0, row)
        fuel_after = fuel.view(-1).index_select(0, row) - fly / cache.endurance_h.index_select(0, inst)
        home = cache.home_f.view(-1).index_select(0, inst * n + (at - row * n))
        f = uav_bias_features(fly, fuel_after, home)
        extra = None  # [K or 1, hidden]: the other inputs' share of the hidden layer
        if self.vehicle_aware:
            hidden = self.node_bias_vehicle(cache.vehicle)  # [B, hidden]
            # one instance: the same for every entry; else each entry's instance
            extra = hidden if hidden.shape[0] == 1 else hidden.index_select(0, inst)
        if self.ugv_aware:
            ready = ugv_ready_h(cache, obs, ridx).view(-1).index_select(0, at)
            clock = obs["clock"].to(fly.dtype).index_select(0, row)
            ugv = self.node_bias_ugv(ugv_bias_features(clock, fly, ready))
            extra = ugv if extra is None else ugv + extra
        out = self._bias(self.node_bias, f, extra)  # [K, 2]: visit i, recharge at i
        return self._put_uav_bias(logits, at, row, n, out)

    @staticmethod
    def _put_uav_bias(logits, at, row, n, out):
        """logits[row, node] += out[:, 0] and logits[row, N + node] += out[:, 1] at the K flat
        (row, node) entries `at`, in place."""
        flat = logits.view(-1)
        visit_at = at + row * n  # (row, node) -> row * 2N + node
        flat.index_add_(0, visit_at, out[:, 0])
        flat.index_add_(0, visit_at + n, out[:, 1])
        return logits

    @staticmethod
    def _bias(mlp, f, vehicle_hidden):
        """A bias MLP on features f, plus the vehicle features' share of its hidden layer (if any)."""
        if vehicle_hidden is None:
            return mlp(f)  # [K, 2]: visit i, recharge at i (or [r, L, 1] for the UGV head)
        return mlp[2](mlp[1](mlp[0](f) + vehicle_hidden.to(f.dtype)))

    def _ugv_logits(self, cache, obs, idx, rows):
        """Scores [r, L] of the L candidate landing points `cand` [r, L] of the UGV rows `rows`."""
        dtype = cache.h.dtype
        n = obs["mask"].shape[1] // 2
        allowed = obs["mask"][rows, n:]  # [r, N] the UGV's actions: recharge at a landing point
        most = obs["uav_valid"].shape[1] if "uav_valid" in obs else n
        most = max(1, min(n, most, int(allowed.sum(1).max())))
        cand = allowed.to(dtype).topk(most, dim=1).indices  # [r, L] distinct nodes
        ridx = idx[rows].long()
        lt = obs["landing_time"][rows].gather(1, cand).to(dtype) * TIME_SCALE
        clock = obs["clock"][rows].to(dtype).unsqueeze(-1) * TIME_SCALE
        h_lt = F.leaky_relu(self.w_lt(torch.stack([lt, lt - clock], -1)))  # [r, L, T]
        h_t = F.relu(self.w_t(clock)).unsqueeze(1)  # [r, 1, T]
        h_time = h_lt + h_t
        node = cache.ugv_node[ridx[:, None], cand]  # [r, L, d]
        key = cache.ugv_k[ridx[:, None], cand]
        h_c = F.relu(node + self.w_c_time(h_time))
        score = (h_c * key).sum(-1) / math.sqrt(self.d)
        if self.dynamic and cache.road_h is not None:
            here = obs["cur_node"][rows].long()  # the UGV's node
            drive = cache.road_h[ridx[:, None], here[:, None], cand]  # [r, L] hours
            lt_h = lt / TIME_SCALE
            clock_h = clock / TIME_SCALE
            arrive = clock_h + drive
            f = torch.stack([2.0 * drive.clamp(max=5.0), (arrive - lt_h).clamp(-5.0, 5.0),
                             (lt_h - clock_h).clamp(-5.0, 5.0)], -1)
            veh = self.ugv_bias_vehicle(cache.vehicle)[ridx][:, None, :] if self.vehicle_aware else None
            score = score + self._bias(self.ugv_bias, f, veh).squeeze(-1)
        return self.clip * torch.tanh(score), cand

    @classmethod
    def from_checkpoint(cls, payload: dict) -> "CoroutePolicy":
        model = cls(**payload.get("config", {}))
        model.load_compatible(payload["model"])
        return model

    def load_compatible(self, state: dict) -> None:
        """load_state_dict, allowing only the zero-initialised extras to be missing: the dynamic heads,
        the vehicle inputs (`vehicle_aware`) and the UGV inputs (`ugv_aware`)."""
        missing, unexpected = self.load_state_dict(state, strict=False)
        bad = [k for k in missing if not k.startswith(("node_bias", "ugv_bias", "vehicle_embed."))]
        if bad or unexpected:
            raise RuntimeError(f"incompatible weights: missing {bad[:5]}, unexpected {unexpected[:5]}")

    # the inputs added to a trained model, zero-initialised (their own learning rate in training)
    VEHICLE_PARAMETERS = ("vehicle_embed.", "node_bias_vehicle.", "ugv_bias_vehicle.", "node_bias_ugv.")


def uav_bias_features(fly_h, fuel_after, home_f) -> torch.Tensor:
    """[..., 5] inputs of the UAV bias MLP for legs of `fly_h` hours that leave `fuel_after` of the
    battery, to nodes `home_f` of a battery from their nearest ground point.

    As the shipped model was trained: flight time, battery left after the leg, battery needed to
    get home, 0, and half the flight time. The 4th and 5th were meant as the wait for the nearest
    UGV and the delay until the recharge could start, but the observation never carried the UGV
    clocks under the key the bias read, so the model learned with the wait at 0 and the delay
    equal to the flight time (found while profiling). A model trained with them can
    put them back here."""
    return torch.stack([2.0 * fly_h, fuel_after.clamp(-2.0, 2.0), home_f.clamp(0.0, 2.0), torch.zeros_like(fly_h),
                        0.5 * fly_h.clamp(0.0, 10.0)], -1)


def ugv_ready_h(cache: PolicyCache, obs: dict, ridx: torch.Tensor) -> torch.Tensor:
    """[s, N] hours: the earliest any UGV of the row could be at node i, after the recharges it was
    already given this round (obs ugv_free_s / ugv_free_node: the env's plan_free / plan_pos);
    FAR_H where no UGV can drive (aerial nodes)."""
    b, rows, n = cache.road_from_h.shape
    free_node = obs["ugv_free_node"].long()  # [s, V] road rows 0 .. N+V-1
    s, v = free_node.shape
    road = cache.road_from_h.reshape(b * rows, n).index_select(0, (ridx[:, None] * rows + free_node).view(-1))
    ready = road.view(s, v, n) + (obs["ugv_free_s"] / HOUR_S).to(road.dtype)[:, :, None]
    return ready.masked_fill(~obs["ugv_valid"][:, :, None], FAR_H).amin(1).clamp(max=FAR_H)


def ugv_bias_features(clock_h, fly_h, ready_h) -> torch.Tensor:
    """[..., 2] the ugv-aware inputs for legs of `fly_h` hours from `clock_h`, to nodes a UGV can
    reach at `ready_h`: the UAV's wait for it there and the delay until a recharge could start."""
    arrive = clock_h + fly_h
    wait = (ready_h - arrive).clamp(-5.0, 5.0)
    delay = 0.5 * (torch.maximum(arrive, ready_h) - clock_h).clamp(0.0, 10.0)
    return torch.stack([wait, delay], -1)


def _vehicle_of(batch, like: torch.Tensor) -> torch.Tensor:
    """[B, K] vehicle features of a batch (zeros, the paper's vehicles, for batches without them)."""
    vehicle = getattr(batch, "vehicle", None)
    if vehicle is None:
        return torch.zeros(like.shape[0], len(VEHICLE_FEATURES), dtype=like.dtype, device=like.device)
    return vehicle.to(like.dtype)


def _is_grouped(idx: torch.Tensor, samples: int) -> bool:
    s = idx.shape[0]
    expect = torch.arange(s, device=idx.device) // samples
    return bool(torch.equal(idx.long(), expect))
