"""A tiny stand-in for coroute_ros.learning.env.CorouteEnv, honouring its interface contract.

One UAV; visit actions for unvisited nodes it can reach and still get home from, recharge actions
at ground nodes; a recharge hands over to the UGV phase (landing at that node), whose only action
is recharging there. Cost is the clock in seconds. Used to test the policy, decoding and training
loop without the real environment. (No tests here.)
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


def test_vehicle_aware_warm_start_equals_the_model_it_starts_from():
    """New vehicle inputs start at zero: the warm-started model decodes exactly like the shipped one
    on any vehicles; after a change to the new weights it differs only off the paper's vehicles."""
    from coroute_ros.learning.rollout import rollout
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.instance_batch import InstanceBatch

    from coroute_ros.learning.policy import CoroutePolicy

    old = CoroutePolicy(d=32, heads=4, layers=1, ff=64).eval()
    new = CoroutePolicy(d=32, heads=4, layers=1, ff=64, vehicle_aware=True).eval()
    new.load_compatible(old.state_dict())
    assert new.config["vehicle_aware"] and "vehicle_aware" not in old.config
    batch = InstanceBatch.random(12, 15, 5, 2, 1, torch.Generator().manual_seed(4), vehicles="random",
                                 paper_share=0.5)
    env = CorouteEnv()
    with torch.no_grad():
        before, _, _ = rollout(old, env, batch, old.encode(batch), 1, "greedy")
        same, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
        torch.nn.init.normal_(new.vehicle_embed.weight, std=1.0)
        new.node_bias_vehicle.weight.normal_(std=1.0)
        changed, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
    assert torch.equal(before, same)
    paper = ~batch.vehicle.any(1)
    assert 0 < int(paper.sum()) < 12
    assert not torch.equal(before[~paper], changed[~paper])
    # the paper's rows see zero features, but batch norm mixes rows in training only: eval is per row
    assert torch.equal(before[paper], changed[paper])


def test_ugv_aware_warm_start_equals_the_model_it_starts_from():
    """The UGV inputs start at zero too: the warm start decodes exactly like its model, and a change
    to their weights changes the rollouts of teams whose UGVs are away from the UAV."""
    from coroute_ros.learning.rollout import rollout
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.instance_batch import InstanceBatch

    from coroute_ros.learning.policy import CoroutePolicy

    old = CoroutePolicy(d=32, heads=4, layers=1, ff=64, vehicle_aware=True).eval()
    with torch.no_grad():  # a bias MLP whose output layer is trained (not its zero start)
        old.node_bias[2].weight.normal_(std=1.0, generator=torch.Generator().manual_seed(5))
    new = CoroutePolicy(d=32, heads=4, layers=1, ff=64, vehicle_aware=True, ugv_aware=True).eval()
    new.load_compatible(old.state_dict())
    assert new.config["ugv_aware"] and "ugv_aware" not in old.config
    assert CoroutePolicy.from_checkpoint({"config": new.config, "model": new.state_dict()}).ugv_aware
    batch = InstanceBatch.random(12, 15, 5, 2, 1, torch.Generator().manual_seed(4))
    env = CorouteEnv()
    with torch.no_grad():
        before, _, _ = rollout(old, env, batch, old.encode(batch), 1, "greedy")
        same, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
        new.node_bias_ugv.weight.normal_(std=3.0)
        changed, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
    assert torch.equal(before, same)
    assert not torch.equal(before, changed)
