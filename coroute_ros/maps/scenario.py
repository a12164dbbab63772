"""The paper's scenario on a real map: ground points among the map's recharge stops, aerial points
drawn around them exactly as on the paper's network (docs/PROBLEM.md section 2, `generator.aerial_offsets`)."""
from __future__ import annotations

import numpy as np

from ..problem.errors import InstanceError
from ..problem.generator import DISTRIBUTIONS, check_counts, scenario_tasks, team_names
from ..problem.instance import Instance
from ..problem.params import VehicleParams
from .roads_file import RoadMap


def generate_on_map(road_map: RoadMap, aerial: int, ground: int | None = None, uavs: int = 1, ugvs: int = 1,
                    dist: str = "uniform", seed: int = 0, params: VehicleParams | None = None) -> Instance:
    """A UxGy instance on `road_map`, deterministic for `seed`.

    Ground points: all the map's ground nodes when `ground` is None or their number, else `ground` of
    them drawn without replacement; the depot is one of them, drawn at random. Aerial points: pooled
    candidates around each ground point, `aerial` kept at random, as in the paper's generator.
    """
    params = params or VehicleParams()
    if dist not in DISTRIBUTIONS:
        raise InstanceError("dist", f"must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    stops = list(road_map.ground_nodes)
    ground = len(stops) if ground is None else ground
    if not 1 <= ground <= len(stops):
        raise InstanceError("ground", f"must be between 1 and the map's {len(stops)} ground points, got {ground}")
    check_counts(aerial, uavs, ugvs)
    rng = np.random.default_rng(seed)
    nodes = stops if ground == len(stops) else sorted(int(n) for n in rng.choice(stops, size=ground, replace=False))
    depot = int(rng.integers(len(nodes)))
    roads = road_map.roads
    tasks = scenario_tasks(rng, roads, nodes, aerial, dist)
    name = f"{road_map.name}-U{aerial}G{ground}-{dist}-s{seed}"
    return Instance(name, params, roads, tasks, f"g{depot}", team_names(uavs, ugvs), None, road_map.frame_id,
                    road_map.geo)


def scenario_from_map_file(map_file, aerial: int, ground: int | None, uavs: int, ugvs: int,
                           dist: str = "uniform", seed: int = 0) -> Instance:
    """Load a `coroute.roads/1` file and generate a scenario instance on it (for the planner's `map_file`)."""
    return generate_on_map(RoadMap.load(map_file), aerial, ground, uavs, ugvs, dist, seed)
