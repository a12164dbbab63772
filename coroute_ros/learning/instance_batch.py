"""Static per-instance tensors for the batched environment, padded so one batch mixes sizes and teams.

Everything the environment needs about an instance is computed here once (flight distances, energy,
road times between ground points, nearest-ground energy, start state) and indexed by instance at
every step, never copied per sample. Times and energies are float64: a mission sums a few hundred
legs and the plan checker compares mission times to 0.1 s, which float32 cannot promise at ~10^4 s.

Every tensor attribute has the batch as its first dimension, so a shallow copy whose tensors are
`repeat_interleave`d (the decoder's symmetry augmentation) is still a valid batch; `source_index`
maps each row back to `instances` for `to_instances` / `CorouteEnv.to_plans`.

Node layout per instance: the instance's tasks in file order (0 .. n-1), then padding up to N.
Road-time rows have V extra entries: row N + v is UGV v's start road node, which may be a road node
that is no task point (mid-mission state), so UGV positions live in 0 .. N+V-1.
"""
from __future__ import annotations

import copy
import math

import numpy as np
import torch

from ..problem.generator import GAUSSIAN_SIGMA_M, RADIUS_M, RAYLEIGH_SCALE_M, aerial_radius_factor, team_names
from ..problem.instance import AERIAL, GROUND, Instance, Task
from ..problem.params import VehicleParams
from ..problem.roads import PAPER_ROAD_ENDS_KM, paper_road_network
from ..problem.rules import BATTERY_SLACK_J, LINEAR, rules_of  # noqa: F401 (BATTERY_SLACK_J: re-exported)
from .vehicle_features import features_of, params_from_row, random_vehicles, vehicle_features

COORD_SCALE_M = 20000.0  # the paper's area is about 20 km across
# Centre of the box of the paper's road network (x 3-10 km, y 5-12 km). The encoder's coordinates are
# shifted so that any instance's roads are centred there: a real map's frame is centred on its own
# origin, and the policy (trained on the paper's network, batch norm with running statistics) is not
# translation invariant. The shift is exactly 0 for instances on the paper's network.
PAPER_ROADS_CENTRE_M = np.array([6500.0, 8500.0])
FAR = 1e18  # "unreachable" road time / energy (finite so max/min/where stay NaN-free)


class InstanceBatch:
    # encoder inputs
    coords: torch.Tensor  # [B, N, 2] float32, metres / COORD_SCALE_M, padding 0
    is_ground: torch.Tensor  # [B, N] bool
    node_valid: torch.Tensor  # [B, N] bool
    uav_valid: torch.Tensor  # [B, U] bool
    ugv_valid: torch.Tensor  # [B, V] bool
    # environment tables (float64, seconds / joules)
    fly_time: torch.Tensor  # [B, N, N] s
    energy: torch.Tensor  # [B, N, N] J
    home_energy: torch.Tensor  # [B, N] J to the nearest ground point (FAR for padding)
    nearest_ground: torch.Tensor  # [B, N] long: the ground point nearest to each node (home_energy's)
    serves: torch.Tensor  # [B, N, N] float32 1/0: from ground g a full battery reaches j and a ground point after
    road_time: torch.Tensor  # [B, N+V, N] s from a ground point / UGV start to a ground point (FAR otherwise)
    battery_j: torch.Tensor  # [B] J, full battery
    reserve_j: torch.Tensor  # [B] J every landing keeps (params.battery_reserve of battery_j)
    usable_j: torch.Tensor  # [B] J above the reserve in a full battery: what the policy is shown as its battery
    recharge_s: torch.Tensor  # [B]
    recharge_min_s: torch.Tensor  # [B] (the linear model's shortest recharge)
    recharge_linear: torch.Tensor  # [B] bool: recharge_model == "linear" (problem/rules.py)
    start_time: torch.Tensor  # [B] s
    visited0: torch.Tensor  # [B, N] bool, padding True
    uav_pos0: torch.Tensor  # [B, U] long node
    uav_clock0: torch.Tensor  # [B, U] s
    uav_battery0: torch.Tensor  # [B, U] J
    uav_airborne0: torch.Tensor  # [B, U] bool: must end with a recharge (airborne or drained at the start)
    ugv_clock0: torch.Tensor  # [B, V] s
    ugv_near_node0: torch.Tensor  # [B, V] long: task node at (or nearest) each UGV's start, for observations
    source_index: torch.Tensor  # [B] long index into `instances`
    vehicle: torch.Tensor  # [B, K] float32 dimensionless features (learning/vehicle_features.py), 0 = the paper's

    def __init__(self, instances: list, tensors: dict):
        self.instances = instances  # Instance objects, or None entries for random batches built lazily
        for k, v in tensors.items():
            setattr(self, k, v)

    # ---- shapes ---------------------------------------------------------------------------
    @property
    def size(self) -> int:
        return self.coords.shape[0]

    @property
    def num_nodes(self) -> int:
        return self.coords.shape[1]

    @property
    def num_uavs(self) -> int:
        return self.uav_valid.shape[1]

    @property
    def num_ugvs(self) -> int:
        return self.ugv_valid.shape[1]

    @property
    def device(self):
        return self.coords.device

    def to(self, device) -> "InstanceBatch":
        out = copy.copy(self)
        for k, v in vars(self).items():
            if isinstance(v, torch.Tensor):
                setattr(out, k, v.to(device))
        return out

    def instance(self, row: int) -> Instance:
        """The Instance object of batch row `row` (built on demand for random batches)."""
        s = int(self.source_index[row])
        if self.instances[s] is None:
            self._build_random_instances()
        return self.instances[s]

    # ---- from Instance objects ------------------------------------------------------------
    @classmethod
    def from_instances(cls, instances: list, device="cpu") -> "InstanceBatch":
        """Pad and stack instances (any sizes, teams, mid-mission states); a Python loop, once per batch."""
        instances = list(instances)
        B = len(instances)
        N = max(len(i.tasks) for i in instances)
        U = max(len(i.team.uavs) for i in instances)
        V = max(len(i.team.ugvs) for i in instances)
        f64 = np.float64
        t = {
            "coords": np.zeros((B, N, 2), np.float32), "is_ground": np.zeros((B, N), bool),
            "node_valid": np.zeros((B, N), bool), "uav_valid": np.zeros((B, U), bool),
            "ugv_valid": np.zeros((B, V), bool), "fly_time": np.zeros((B, N, N), f64),
            "energy": np.full((B, N, N), FAR, f64), "home_energy": np.full((B, N), FAR, f64),
            "road_time": np.full((B, N + V, N), FAR, f64), "battery_j": np.zeros(B, f64), "reserve_j": np.zeros(B, f64),
            "recharge_s": np.zeros(B, f64), "recharge_min_s": np.zeros(B, f64),
            "recharge_linear": np.zeros(B, bool), "start_time": np.zeros(B, f64),
            "visited0": np.ones((B, N), bool), "uav_pos0": np.zeros((B, U), np.int64),
            "uav_clock0": np.zeros((B, U), f64), "uav_battery0": np.zeros((B, U), f64),
            "uav_airborne0": np.zeros((B, U), bool), "ugv_clock0": np.zeros((B, V), f64),
            "ugv_near_node0": np.zeros((B, V), np.int64), "source_index": np.arange(B, dtype=np.int64),
            "vehicle": np.array([features_of(i.params) for i in instances], np.float32),
        }
        for b, inst in enumerate(instances):
            p = inst.params
            n = len(inst.tasks)
            dist = inst.flight_distances
            ground = inst.ground_indices
            t["coords"][b, :n] = (inst.positions + encoder_shift(inst)) / COORD_SCALE_M
            t["is_ground"][b, :n] = inst.is_ground
            t["node_valid"][b, :n] = True
            t["fly_time"][b, :n, :n] = dist / p.uav_speed
            t["energy"][b, :n, :n] = dist * p.energy_per_m  # exactly the simulator's expression
            t["home_energy"][b, :n] = dist[:, ground].min(axis=1) * p.energy_per_m
            road = inst.roads.distances
            rn = inst.road_nodes
            t["road_time"][b][np.ix_(ground, ground)] = road[np.ix_(rn[ground], rn[ground])] / p.ugv_speed
            t["battery_j"][b], t["recharge_s"][b] = p.uav_battery_j, p.recharge_s
            t["reserve_j"][b] = rules_of(inst).reserve_j
            t["recharge_min_s"][b], t["recharge_linear"][b] = p.recharge_min_s, p.recharge_model == LINEAR
            t["start_time"][b] = inst.start_time()
            t["visited0"][b, :n] = False
            for tid in inst.start_visited():
                t["visited0"][b, inst.index(tid)] = True
            for k, name in enumerate(inst.team.uavs):
                s = inst.uav_start(name)
                pos = inst.index(s.at)
                t["uav_valid"][b, k] = True
                t["uav_pos0"][b, k], t["uav_clock0"][b, k], t["uav_battery0"][b, k] = pos, s.ready_s, s.battery_j
                # the kernel's rule for "this UAV flew, so it must end on a UGV"
                t["uav_airborne0"][b, k] = rules_of(inst).must_land_at_start(bool(inst.is_ground[pos]), s.battery_j)
            for v, name in enumerate(inst.team.ugvs):
                s = inst.ugv_start(name)
                t["ugv_valid"][b, v] = True
                t["ugv_clock0"][b, v] = s.ready_s
                from_start = road[s.at_node, rn[ground]] / p.ugv_speed
                t["road_time"][b, N + v, ground] = np.where(np.isfinite(from_start), from_start, FAR)
                t["ugv_near_node0"][b, v] = ground[int(np.argmin(from_start))]
        tensors = {k: torch.as_tensor(v, device=device) for k, v in t.items()}
        tensors["usable_j"] = tensors["battery_j"] - tensors["reserve_j"]
        tensors["nearest_ground"] = _nearest_ground(tensors["energy"], tensors["is_ground"])
        tensors["serves"] = _serves(tensors["energy"], tensors["home_energy"], tensors["is_ground"],
                                    tensors["node_valid"], tensors["usable_j"])
        return cls(instances, tensors)

    # ---- random instances, all tensor ops (training) --------------------------------------
    @classmethod
    def random(cls, batch: int, aerial: int, ground: int, uavs: int, ugvs: int,
               generator: torch.Generator | None = None, dist: str = "uniform",
               device="cpu", vehicles: str = "paper", paper_share: float = 0.3) -> "InstanceBatch":
        """`batch` UxGy instances drawn like problem/generator.py (paper roads), no loops over instances.
        Task order as there: ground points g0.. (road ends first), then aerial a0..

        `vehicles="paper"`: every row has the default VehicleParams; `"random"`: each row draws its
        own vehicle set (learning/vehicle_features.py), a share `paper_share` of them the paper's, and its
        aerial radius shrinks with a short range as generate() does."""
        roads = paper_road_network()
        if vehicles not in ("paper", "random"):
            raise ValueError(f"vehicles must be paper or random, got {vehicles!r}")
        nodes = torch.as_tensor(roads.nodes, dtype=torch.float64, device=device)  # [R, 2]
        road_d = torch.as_tensor(roads.distances, dtype=torch.float64, device=device)
        ends = [roads.node_of_position(x * 1000.0, y * 1000.0) for x, y in PAPER_ROAD_ENDS_KM]
        others = torch.tensor([i for i in range(roads.size) if i not in ends], device=device)
        if not len(ends) <= ground <= roads.size:
            raise ValueError(f"ground must be between {len(ends)} and {roads.size}")
        B, G, A = batch, ground, aerial

        def rand(*shape):
            return torch.rand(*shape, generator=generator, dtype=torch.float64, device=device)

        # the paper's vehicles draw nothing, so their batches are the same as before vehicles existed
        veh = random_vehicles(B, rand, paper_share) if vehicles == "random" else None
        if veh is None:
            p = VehicleParams()
            veh = {k: torch.full((B,), float(v), dtype=torch.float64, device=device) for k, v in (
                ("battery_j", p.uav_battery_j), ("power_w", p.uav_power_w), ("uav_speed", p.uav_speed),
                ("ugv_speed", p.ugv_speed), ("recharge_s", p.recharge_s), ("recharge_min_s", p.recharge_min_s))}
            veh["linear"] = torch.full((B,), p.recharge_model == LINEAR, dtype=torch.bool, device=device)
        energy_per_m = veh["power_w"] / veh["uav_speed"]  # [B], as VehicleParams.energy_per_m
        reach = aerial_radius_factor(veh["battery_j"] / veh["power_w"] * veh["uav_speed"])  # [B]

        # ground points: the road ends plus G-3 other road nodes without replacement (sorted, as generate())
        pick = rand(B, len(others)).argsort(1)[:, :G - len(ends)]
        extra = others[pick].sort(1).values
        ground_nodes = torch.cat([torch.tensor(ends, device=device).expand(B, -1), extra], 1)  # [B, G]
        depot = (rand(B) * G).long().clamp_max(G - 1)
        gxy = nodes[ground_nodes]  # [B, G, 2]
        if A:
            centres = gxy.repeat_interleave(A, dim=1)  # [B, G*A, 2]
            offsets = _random_offsets(rand, B, G * A, dist, generator, device)
            if vehicles == "random":
                offsets = offsets * reach[:, None, None]
            keep = rand(B, G * A).argsort(1)[:, :A]
            axy = torch.gather(centres + offsets, 1, keep[..., None].expand(-1, -1, 2))
        else:
            axy = torch.zeros(B, 0, 2, dtype=torch.float64, device=device)
        xy = torch.cat([gxy, axy], 1)  # [B, N, 2] metres
        N = G + A
        is_ground = torch.zeros(B, N, dtype=torch.bool, device=device)
        is_ground[:, :G] = True
        dist_m = torch.sqrt(((xy[:, :, None, :] - xy[:, None, :, :]) ** 2).sum(-1))
        energy = dist_m * energy_per_m[:, None, None]
        road_time = torch.full((B, N + ugvs, N), FAR, dtype=torch.float64, device=device)
        gg = road_d[ground_nodes[:, :, None], ground_nodes[:, None, :]] / veh["ugv_speed"][:, None, None]  # [B, G, G]
        road_time[:, :G, :G] = gg
        depot_row = gg[torch.arange(B, device=device), depot]  # [B, G]
        road_time[:, N:, :G] = depot_row[:, None, :]
        visited0 = torch.zeros(B, N, dtype=torch.bool, device=device)
        visited0[torch.arange(B, device=device), depot] = True

        def full(shape, value, dtype):
            return torch.full(shape, value, dtype=dtype, device=device)

        tensors = {
            "coords": (xy / COORD_SCALE_M).float(), "is_ground": is_ground,
            "node_valid": full((B, N), True, torch.bool), "uav_valid": full((B, uavs), True, torch.bool),
            "ugv_valid": full((B, ugvs), True, torch.bool), "fly_time": dist_m / veh["uav_speed"][:, None, None],
            "energy": energy, "home_energy": energy[:, :, :G].min(-1).values, "road_time": road_time,
            "battery_j": veh["battery_j"].clone(), "reserve_j": full((B,), 0.0, torch.float64),
            "usable_j": veh["battery_j"].clone(), "recharge_s": veh["recharge_s"].clone(),
            "recharge_min_s": veh["recharge_min_s"].clone(), "recharge_linear": veh["linear"].clone(),
            "start_time": full((B,), 0.0, torch.float64), "visited0": visited0,
            "uav_pos0": depot[:, None].expand(B, uavs).clone(), "uav_clock0": full((B, uavs), 0.0, torch.float64),
            "uav_battery0": veh["battery_j"][:, None].expand(B, uavs).clone(),
            "uav_airborne0": full((B, uavs), False, torch.bool), "ugv_clock0": full((B, ugvs), 0.0, torch.float64),
            "ugv_near_node0": depot[:, None].expand(B, ugvs).clone(),
            "source_index": torch.arange(B, device=device),
            "vehicle": vehicle_features(veh["battery_j"], veh["power_w"], veh["uav_speed"], veh["ugv_speed"],
                                        veh["recharge_s"], veh["linear"], veh["recharge_min_s"]).to(device),
            # kept so to_instances() can rebuild exact Instance objects
            "_road_nodes": ground_nodes, "_xy": xy, "_depot": depot,
            "_vehicles": {k: v.cpu() for k, v in veh.items()},
        }
        tensors["nearest_ground"] = _nearest_ground(energy, is_ground)
        tensors["serves"] = _serves(energy, tensors["home_energy"], is_ground, tensors["node_valid"],
                                    tensors["usable_j"])
        out = cls([None] * B, tensors)
        out._random_spec = (aerial, ground, uavs, ugvs, dist)
        return out

    def to_instances(self) -> list:
        """Instance objects, one per batch row (rows of a repeated batch share their source's)."""
        src = self.source_index.tolist()
        if any(self.instances[s] is None for s in src):
            self._build_random_instances()
        return [self.instances[s] for s in src]

    def _build_random_instances(self) -> None:
        aerial, ground, uavs, ugvs, dist = self._random_spec
        roads = paper_road_network()
        xy = self._xy.cpu().numpy()
        rn = self._road_nodes.cpu().numpy()
        depot = self._depot.cpu().numpy()
        src = self.source_index.cpu().numpy()
        for row, s in enumerate(src):
            if self.instances[s] is not None:
                continue
            tasks = [Task(f"g{i}", GROUND, float(roads.nodes[n][0]), float(roads.nodes[n][1]), int(n))
                     for i, n in enumerate(rn[row])]
            tasks += [Task(f"a{i}", AERIAL, float(x), float(y)) for i, (x, y) in enumerate(xy[row, ground:])]
            params = params_from_row(self._vehicles, int(s))
            self.instances[s] = Instance(f"U{aerial}G{ground}-{dist}-rand{s}", params, roads, tasks,
                                         f"g{int(depot[row])}", team_names(uavs, ugvs))


def _nearest_ground(energy, is_ground) -> torch.Tensor:
    return torch.where(is_ground[:, None, :], energy, float("inf")).argmin(-1)


def _serves(energy, home, is_ground, valid, usable) -> torch.Tensor:
    """[B, N, N] float32: 1 where g is a ground point and a full battery flies g -> j -> nearest ground
    keeping the reserve (`usable`: the J above it)."""
    ok = energy + home[:, None, :] <= usable[:, None, None] + 0.9e-6
    ok &= is_ground[:, :, None] & valid[:, None, :]
    return ok.to(torch.float32)


def encoder_shift(inst: Instance) -> np.ndarray:
    """[2] metres added to positions before scaling: centres the roads' box on the paper's."""
    nodes = inst.roads.nodes
    return PAPER_ROADS_CENTRE_M - (nodes.min(axis=0) + nodes.max(axis=0)) / 2.0


def _random_offsets(rand, B: int, count: int, dist: str, generator, device) -> torch.Tensor:
    """[B, count, 2] offsets within RADIUS_M by the named distribution (vectorised rejection)."""
    if dist == "uniform":
        r = RADIUS_M * torch.sqrt(rand(B, count))
        a = rand(B, count) * 2 * math.pi
        return torch.stack([r * torch.cos(a), r * torch.sin(a)], -1)
    if dist not in ("gaussian", "rayleigh"):
        raise ValueError(f"unknown distribution {dist!r}")
    out = torch.zeros(B, count, 2, dtype=torch.float64, device=device)
    todo = torch.ones(B, count, dtype=torch.bool, device=device)
    while bool(todo.any()):
        if dist == "gaussian":
            xy = torch.randn(B, count, 2, generator=generator, dtype=torch.float64, device=device) * GAUSSIAN_SIGMA_M
        else:
            # Rayleigh by inversion: r = s * sqrt(-2 ln(1 - u))
            r = RAYLEIGH_SCALE_M * torch.sqrt(-2.0 * torch.log1p(-rand(B, count)))
            a = rand(B, count) * 2 * math.pi
            xy = torch.stack([r * torch.cos(a), r * torch.sin(a)], -1)
        ok = todo & (xy.norm(dim=-1) <= RADIUS_M)
        out = torch.where(ok[..., None], xy, out)
        todo = todo & ~ok
    return out
