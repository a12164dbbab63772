"""Named benchmark suites: the paper's experiments (Tables 1-4) and a tiny CI smoke suite.

Instance k of a configuration is generate(aerial, ground, uavs, ugvs, dist, seed=seed_base + k), so
every method (and every team of the same size) sees the same task points. With a roads file
(`coroute bench --map`), the same scenario is generated on that real map (`maps.scenario`).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..problem.errors import InputError
from ..problem.generator import generate
from ..problem.road_networks import spec_tag
from ..problem.vehicle_sets import VEHICLE_SETS, vehicle_set

SEED_BASE = 10000
PARETO_BUDGETS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)  # the pareto suite's time limits (s), and its methods
PARETO_METHODS = ("drl", "drl-greedy", "bilevel-ts", "construct-search")
PAPER_TEAMS = ((1, 1), (2, 1), (2, 2), (4, 2))


@dataclass(frozen=True)
class Config:
    aerial: int
    ground: int
    uavs: int
    ugvs: int
    dist: str = "uniform"
    roads: str = "paper"  # a spec of problem/road_networks.py
    map_file: str = ""  # a coroute.roads/1 file: the scenario on that map instead (`roads` is then unused)
    vehicles: str = "paper"  # a named vehicle set of problem/vehicle_sets.py

    @property
    def size(self) -> str:
        return f"U{self.aerial}G{self.ground}"

    @property
    def team(self) -> str:
        return f"{self.uavs}-{self.ugvs}"

    @property
    def group(self) -> str:
        """The table block a configuration belongs to (size and distribution)."""
        if self.map_file:
            return f"{self.size}-{self.dist}-{Path(self.map_file).stem}"
        tag = spec_tag(self.roads)
        veh = "" if self.vehicles == "paper" else f"-{self.vehicles}"
        return f"{self.size}-{tag + '-' if tag else ''}{self.dist}{veh}"

    @property
    def name(self) -> str:
        return f"{self.group}-{self.team}"

    def instance(self, k: int, seed_base: int = SEED_BASE):
        if self.map_file:
            from ..maps.scenario import generate_on_map
            return generate_on_map(_road_map(self.map_file), self.aerial, self.ground, self.uavs, self.ugvs,
                                   self.dist, seed=seed_base + k)
        return generate(self.aerial, self.ground, self.uavs, self.ugvs, self.dist, seed=seed_base + k,
                        roads=self.roads, params=vehicle_set(self.vehicles))


@lru_cache(maxsize=4)
def _road_map(path: str):
    from ..maps.roads_file import RoadMap
    return RoadMap.load(path)


def _grid(sizes, teams, dists=("uniform",)):
    return [Config(a, g, u, v, d) for d in dists for a, g in sizes for u, v in teams]


@dataclass(frozen=True)
class Suite:
    name: str
    configs: tuple
    instances: int = 100
    methods: str = "greedy-construct,bilevel-gls,bilevel-ts,bilevel-sa"
    description: str = ""


SUITES = {
    "table1": Suite("table1", tuple(_grid([(15, 5), (45, 15)], PAPER_TEAMS)),
                    description="training sizes U15G5, U45G15 x teams 1-1, 2-1, 2-2, 4-2 (paper Table 1)"),
    "table2": Suite("table2", tuple(_grid([(60, 20), (75, 25)], PAPER_TEAMS)),
                    description="larger sizes U60G20, U75G25 x the same teams (paper Table 2)"),
    "table3": Suite("table3", tuple(_grid([(75, 25)], [(5, 3), (6, 4)])),
                    description="U75G25 with larger teams 5-3, 6-4 (paper Table 3)"),
    "table4": Suite("table4", tuple(_grid([(45, 15)], PAPER_TEAMS, ("gaussian", "rayleigh"))),
                    description="gaussian and rayleigh task points at U45G15 x teams (paper Table 4)"),
    "optimum": Suite("optimum", tuple(Config(a, g, u, v, roads=r) for r in ("paper", "grid:4x4")
                                      for a, g in ((3, 3), (6, 4)) for u, v in ((1, 1), (2, 1), (3, 1), (2, 2))),
                     instances=50, methods="exact,greedy-construct,drl-greedy,drl:samples=1024,drl:time_limit=2,"
                                           "bilevel-ts:time_limit=3",
                     description="6 and 10 task points (U3G3, U6G4) on the paper's roads and a 4x4 street grid, "
                                 "teams 1-1, 2-1, 3-1 and 2-2, against the proven optimum (exact)"),
    "large": Suite("large", (Config(150, 50, 4, 3, roads="grid:8x8"), Config(300, 60, 8, 5, roads="grid:8x8")),
                   instances=5, methods="greedy-construct,drl:samples=1024,bilevel-ts",
                   description="U150G50 4-3 and U300G60 8-5 on an 8x8 street grid (time, peak memory)"),
    "vehicles": Suite("vehicles", tuple(Config(a, g, u, v, vehicles=veh) for veh in VEHICLE_SETS
                                        for a, g, u, v in ((15, 5, 2, 1), (45, 15, 1, 1), (45, 15, 2, 1))),
                      instances=6, methods="greedy-construct,bilevel-ts,drl:samples=1024",
                      description="U15G5 2-1, U45G15 1-1 and 2-1 under the paper's and seven other vehicle sets "
                                  "(problem/vehicle_sets.py)"),
    "disturbances": Suite("disturbances", (Config(15, 5, 2, 1), Config(45, 15, 2, 1), Config(45, 15, 4, 2)),
                          instances=20, methods="drl:samples=128:time_limit=0.5",
                          description="whole missions in a disturbed world (presets none, calm, windy, gusty x "
                                      "battery reserve 0-20 % x the watch off/on), planner and simulated fleet "
                                      "in-process (coroute_ros/bench/disturbances.py)"),
    "disturbances-defaults": Suite("disturbances-defaults", (Config(15, 5, 2, 1), Config(45, 15, 2, 1), Config(45, 15,
                                                                                                               4, 2)),
                                   instances=100, methods="drl:samples=128:time_limit=0.5",
                                   description="the disturbance suite at the planner node's battery reserve only, "
                                               "the watch off and on (100 missions a world unless --instances "
                                               "says otherwise)"),
    "pareto": Suite("pareto", (Config(15, 5, 2, 1), Config(45, 15, 2, 2), Config(6, 4, 2, 1)), instances=10,
                    methods=",".join(f"{m}:time_limit={b:g}" for m in PARETO_METHODS for b in PARETO_BUDGETS),
                    description="mission time against the time budget (0.25-8 s) for drl, drl-greedy, bilevel-ts "
                                "and the same searches from greedy-construct (construct-search), at U15G5 2-1, "
                                "U45G15 2-2 and 10 task points 2-1 (against the proven optimum)"),
    "smoke": Suite("smoke", (Config(6, 4, 1, 1), Config(6, 4, 2, 2)), instances=3,
                   methods="greedy-construct,bilevel-gls:time_limit=0.5",
                   description="CI: 3 tiny instances, two teams, short limits"),
}


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise InputError("--suite", f"unknown suite {name!r}; choose from {', '.join(SUITES)}")
    return SUITES[name]


def filter_configs(configs, wanted: str | None):
    """Keep configurations whose name contains any comma-separated pattern (e.g. 'U15G5,4-2')."""
    if not wanted:
        return list(configs)
    pats = [p.strip() for p in wanted.split(",") if p.strip()]
    kept = [c for c in configs if any(p in c.name for p in pats)]
    if not kept:
        raise InputError("--configs", f"no configuration matches {wanted!r}; have {', '.join(c.name for c in configs)}")
    return kept
