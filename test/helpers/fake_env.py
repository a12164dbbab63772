"""A tiny stand-in for coroute_ros.learning.env.CorouteEnv, honouring its interface contract.

One UAV; visit actions for unvisited nodes it can reach and still get home from, recharge actions
at ground nodes; a recharge hands over to the UGV phase (landing at that node), whose only action
is recharging there. Cost is the clock in seconds. Used to test the policy, decoding and training
loop without the real environment.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class FakeState:
    idx: torch.Tensor
    visited: torch.Tensor
    cur: torch.Tensor
    fuel: torch.Tensor
    clock: torch.Tensor
    phase: torch.Tensor
    land: torch.Tensor
    land_t: torch.Tensor
    done: torch.Tensor
    steps: int = 0


class FakeEnv:
    penalty_s = 48000.0

    def __init__(self, agent_selection="sortie", assignment="proximity", penalty_s=48000):
        self.penalty_s = float(penalty_s)
        self.steps_seen = 0

    def _dist(self, batch, idx):
        c = batch.coords.double()[idx]
        return torch.cdist(c, c)  # [S, N, N], ~1 = 20 km

    def reset(self, batch, samples=1):
        b, n = batch.node_valid.shape
        s = b * samples
        idx = torch.arange(s) // samples
        visited = ~batch.node_valid[idx].clone()
        depot = batch.is_ground[idx].float().argmax(1)
        visited[torch.arange(s), depot] = True
        z = torch.zeros(s, dtype=torch.float64)
        self._d = self._dist(batch, idx)
        self._g = batch.is_ground[idx] & batch.node_valid[idx]
        dg = self._d.masked_fill(~self._g[:, None, :], 1e9).min(2).values  # [S, N] to nearest ground
        self._home = dg
        return FakeState(idx, visited, depot, z + 1.0, z.clone(), torch.zeros(s, dtype=torch.long),
                         torch.zeros(s, n, dtype=torch.bool), torch.zeros(s, n, dtype=torch.float64),
                         torch.zeros(s, dtype=torch.bool))

    def max_steps(self, batch):
        return 4 * batch.num_nodes + 4

    def all_done(self, state):
        return bool(state.done.all())

    def observe(self, state):
        s, n = state.visited.shape
        ar = torch.arange(s)
        d = self._d[ar, state.cur]  # [S, N]
        reach = (d + self._home <= state.fuel[:, None]) & ~state.visited
        rech = self._g & (d <= state.fuel[:, None])
        # recharge only after a visit this sortie, or when no visit fits (no ping-pong)
        rech = rech & ((state.fuel < 1.0) | ~reach.any(1))[:, None]
        uav = (state.phase == 0) & ~state.done
        visit_mask = reach & uav[:, None]
        rech_mask = rech & uav[:, None]
        ugv = (state.phase == 1) & ~state.done
        rech_mask = rech_mask | (state.land & ugv[:, None])
        mask = torch.cat([visit_mask, rech_mask], 1)
        return {"mask": mask, "instance_index": state.idx, "visited": state.visited, "phase": state.phase,
                "cur_node": state.cur, "fuel": state.fuel.float(), "clock": state.clock.float(),
                "landing": state.land, "landing_time": state.land_t.float()}

    def step(self, state, action):
        self.steps_seen += 1
        s, n = state.visited.shape
        ar = torch.arange(s)
        act = ~state.done
        node = action % n
        is_rech = action >= n
        d = self._d[ar, state.cur, node]
        uav = act & (state.phase == 0)
        ugv = act & (state.phase == 1)
        visited = state.visited.clone()
        visited[ar[uav], node[uav]] = True
        clock = state.clock + torch.where(uav, d * 20000 / 10 / 3600, torch.zeros_like(d))
        fuel = torch.where(uav, state.fuel - d, state.fuel)
        land = state.land.clone()
        land_t = state.land_t.clone()
        to_ugv = uav & is_rech
        land[ar[to_ugv], node[to_ugv]] = True
        land_t[ar[to_ugv], node[to_ugv]] = clock[to_ugv]
        phase = torch.where(to_ugv, torch.ones_like(state.phase), state.phase)
        clock = torch.where(ugv, clock + 0.25, clock)
        fuel = torch.where(ugv, torch.ones_like(fuel), fuel)
        land = land & ~ugv[:, None]
        phase = torch.where(ugv, torch.zeros_like(phase), phase)
        done = state.done | (ugv & visited.all(1))
        return FakeState(state.idx, visited, torch.where(uav, node, state.cur), fuel, clock, phase, land, land_t,
                         done, state.steps + 1)

    def cost(self, state):
        return (state.clock * 3600).float() + (~state.done).float() * self.penalty_s

    def to_plans(self, batch, state, rows):
        return [None for _ in rows]
