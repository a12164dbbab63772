"""Instance generator for the paper's scenario (docs/PROBLEM.md section 2)."""
from __future__ import annotations

import numpy as np

from .errors import InstanceError
from .instance import AERIAL, GROUND, Instance, Task, Team
from .params import VehicleParams
from .road_networks import road_network, spec_tag
from .roads import PAPER_ROAD_ENDS_KM, RoadNetwork
from .rules import rules_of

DISTRIBUTIONS = ("uniform", "gaussian", "rayleigh")
RADIUS_M = 7000.0
GAUSSIAN_SIGMA_M = 2500.0
RAYLEIGH_SCALE_M = 3500.0


def aerial_radius_factor(range_m):
    """How much the scenario's aerial radius shrinks for a short-range UAV: min(1, range / paper range).

    The paper's aerial points lie up to RADIUS_M from a ground point, which its UAV (14.5 km range)
    just reaches and returns from; a UAV with less range gets the scenario scaled to its reach, so
    generated instances stay feasible. 1 for the paper's vehicles and longer ranges; works on
    numbers and on torch tensors."""
    ratio = range_m / VehicleParams().range_m
    return ratio.clamp(max=1.0) if hasattr(ratio, "clamp") else min(1.0, float(ratio))


def team_names(uavs: int, ugvs: int) -> Team:
    return Team(tuple(f"uav{i}" for i in range(uavs)), tuple(f"ugv{i}" for i in range(ugvs)))


def aerial_offsets(rng: np.random.Generator, count: int, dist: str) -> np.ndarray:
    """`count` offsets within RADIUS_M, by the named distribution (rejection beyond the radius)."""
    if dist == "uniform":
        r = RADIUS_M * np.sqrt(rng.random(count))
        a = rng.random(count) * 2 * np.pi
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    out = np.empty((0, 2))
    while len(out) < count:
        need = count - len(out)
        if dist == "gaussian":
            xy = rng.normal(0.0, GAUSSIAN_SIGMA_M, size=(need, 2))
        else:
            r = rng.rayleigh(RAYLEIGH_SCALE_M, size=need)
            a = rng.random(need) * 2 * np.pi
            xy = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        out = np.concatenate([out, xy[np.hypot(xy[:, 0], xy[:, 1]) <= RADIUS_M]])
    return out[:count]


def check_counts(aerial: int, uavs: int, ugvs: int) -> None:
    """A scenario's aerial task count and team size, or InstanceError naming the field."""
    if aerial < 0:
        raise InstanceError("tasks", f"must be >= 0, got {aerial}")
    if uavs < 1 or ugvs < 1:
        raise InstanceError("team", "needs at least one UAV and one UGV")


def scenario_tasks(rng, roads, ground_nodes: list, aerial: int, dist: str, radius_factor: float = 1.0) -> list:
    """Ground tasks g0.. at `ground_nodes`, then `aerial` aerial tasks a0..: `aerial` candidates drawn
    around each ground point (`aerial_offsets`, scaled by `radius_factor`), pooled, and `aerial` of
    them kept at random."""
    tasks = [Task(f"g{i}", GROUND, float(roads.nodes[n][0]), float(roads.nodes[n][1]), int(n))
             for i, n in enumerate(ground_nodes)]
    if aerial:
        centres = np.repeat(roads.nodes[ground_nodes], aerial, axis=0)
        candidates = centres + radius_factor * aerial_offsets(rng, len(centres), dist)
        keep = rng.choice(len(candidates), size=aerial, replace=False)
        tasks += [Task(f"a{i}", AERIAL, float(x), float(y)) for i, (x, y) in enumerate(candidates[keep])]
    return tasks


def generate(aerial: int, ground: int, uavs: int = 1, ugvs: int = 1, dist: str = "uniform",
             seed: int = 0, roads: RoadNetwork | str | None = None,
             params: VehicleParams | None = None) -> Instance:
    """A UxGy instance: `aerial` aerial and `ground` ground task points, deterministic for `seed`.

    `roads` is a network or a spec of problem/road_networks.py (default: the paper's network)."""
    tag = "" if isinstance(roads, RoadNetwork) else spec_tag(roads)
    roads = roads if isinstance(roads, RoadNetwork) else road_network(roads)
    params = params or VehicleParams()
    if dist not in DISTRIBUTIONS:
        raise InstanceError("dist", f"must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    ends = [roads.node_of_position(x * 1000.0, y * 1000.0) for x, y in PAPER_ROAD_ENDS_KM]
    # the paper's road ends are always ground points; a named grid or planar network has no ends
    ends = [e for e in ends if e is not None] if not tag else []
    if not max(len(ends), 1) <= ground <= roads.size:
        raise InstanceError("ground", f"must be between {max(len(ends), 1)} and {roads.size}, got {ground}")
    check_counts(aerial, uavs, ugvs)
    rng = np.random.default_rng(seed)
    others = [n for n in range(roads.size) if n not in ends]
    extra = rng.choice(others, size=ground - len(ends), replace=False).tolist() if ground > len(ends) else []
    ground_nodes = ends + sorted(int(n) for n in extra)
    depot = int(rng.integers(len(ground_nodes)))
    # a UAV flown with a battery reserve reaches less: the scenario shrinks to what it can serve
    tasks = scenario_tasks(rng, roads, ground_nodes, aerial, dist, aerial_radius_factor(
        params.range_m * (1.0 - params.battery_reserve)))
    name = f"U{aerial}G{ground}-{tag + '-' if tag else ''}{dist}-s{seed}"
    return Instance(name, params, roads, tasks, f"g{depot}", team_names(uavs, ugvs))


def task_points_within_reach(inst, count: int, seed: int) -> list:
    """`count` new aerial task points (as a tasks message lists them) within 4 km of a ground point
    and inside the kernel's task radius with 5 % to spare: what a mission adds while it flies."""
    rng = np.random.default_rng(seed + 1000)
    ground = inst.positions[inst.is_ground]
    rules = rules_of(inst)
    spare_m = 0.05 * rules.task_radius_m
    out = []
    while len(out) < count:
        c = ground[rng.integers(len(ground))]
        r, a = 4000 * np.sqrt(rng.random()), rng.random() * 2 * np.pi
        x, y = c[0] + r * np.cos(a), c[1] + r * np.sin(a)
        if rules.within_reach(np.hypot(ground[:, 0] - x, ground[:, 1] - y).min(), margin_m=spare_m):
            out.append({"id": f"new{len(out)}", "kind": "aerial", "x": round(float(x), 1), "y": round(float(y), 1)})
    return out
