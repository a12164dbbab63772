"""What a disturbed world costs a planner that knows it (docs/RESULTS.md, A world that is not the model).

The disturbance suite compares each disturbed mission with the same mission undisturbed (planned with
no reserve and no watch). Part of that cost is the world itself: a headwind draws more per metre, an
aged battery holds less, a UGV stops in traffic, and no planner wins that back. This script flies the
suite's missions (bench/disturbances.py: U15G5 2-1 unless --size says otherwise, drl with 128 samples
and 0.5 s a replan) with a planner that knows the world from its first plan: the mean energy per
metre, ground speed and battery health, and the noise of a leg, its margin and reserve sized to that
noise as mission/measured.py sizes them once the legs have measured it. That is the best the
planner's own estimate can reach. Beside it, the planner node's defaults, which learn the world from
the fleet's reports.

Each preset is flown as it is and "steady": its biases and battery health alone, with no noise, no
UGV stops and no recharge jitter (the headwind, not the gusts).

Usage: python bench/world_cost.py [--missions 40] [--presets none,calm,windy,gusty] [--size 15,5,2,1]
                                  [--out FOLDER]
(FOLDER gets summary.md, the table, and runs.jsonl, where it ran: bench/results/world_cost)
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import torch  # noqa: E402

from coroute_ros.bench import machine  # noqa: E402
from coroute_ros.bench.disturbances import mission_instance, run_mission, sweep_settings  # noqa: E402
from coroute_ros.mission.disturbance import PRESETS, Disturbance  # noqa: E402
from coroute_ros.mission.measured import SORTIE_LEGS, WorldEstimate  # noqa: E402
from coroute_ros.mission.model import MissionModel  # noqa: E402
from coroute_ros.planners.defaults import BATTERY_RESERVE  # noqa: E402

OPTIONS = {"samples": 128, "time_limit": 0.5}  # the disturbance suite's planner
SIZE = "15,5,2,1"  # aerial tasks, ground points, UAVs, UGVs: U15G5 2-1
SEED_BASE = 10000


class KnownWorld(WorldEstimate):
    """The world's true means and noise, known before any leg is flown."""

    def __init__(self, world: Disturbance):
        super().__init__()
        d = world
        # a leg draws energy x power factor / speed factor; both factors are mean-one log-normals times a bias
        self.energy = (1.0 + d.uav_power_bias) * math.exp(d.uav_speed_noise ** 2) / (1.0 + d.uav_speed_bias)
        self.speed = (1.0 + d.uav_speed_bias) * math.exp(-d.uav_speed_noise ** 2)  # pooled metres / pooled seconds
        self.sd = math.hypot(d.uav_power_noise, d.uav_speed_noise)
        self.health = d.battery_health

    def _ratios(self, params, agent=None):
        return self.energy, self.speed

    def noise(self, params):
        return self.sd

    def sortie_deviation(self, params):
        return self.sd * math.sqrt(1.0 / SORTIE_LEGS)  # the mean is known: only a sortie's own noise

    def battery_health(self, params):
        return self.health


class KnowingModel(MissionModel):
    """A mission model whose first plan, too, is made for the known world."""

    def __init__(self, inst, known: KnownWorld):
        super().__init__(inst)
        self.known = known

    def planning_params(self, estimate=None, notes=None):
        return super().planning_params(self.known if estimate is None else estimate, notes)


def steady(world: Disturbance) -> Disturbance:
    return dataclasses.replace(world, uav_power_noise=0.0, uav_speed_noise=0.0, ugv_speed_noise=0.0,
                               ugv_stop_probability=0.0, ugv_stop_mean_s=0.0, recharge_jitter=0.0)


def cell(drawn, reference, world: Disturbance, knows: bool) -> dict:
    settings = sweep_settings("drl", OPTIONS, BATTERY_RESERVE, True)
    losing, complete, ratios = 0, 0, []
    for k, (inst, new_tasks) in enumerate(drawn):
        known = KnownWorld(world)
        extra = {"model": KnowingModel(inst, known), "estimate": known} if knows else {}
        o = run_mission(inst, new_tasks, world, k, settings, **extra)
        losing += bool(o.uavs_lost)
        complete += o.complete
        if o.complete and not o.uavs_lost:
            ratios.append(o.mission_s / reference[k])
    return {"losing": losing, "complete": complete, "cost": statistics.mean(ratios) - 1 if ratios else math.nan}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=40)
    ap.add_argument("--presets", default="none,calm,windy,gusty")
    ap.add_argument("--size", default=SIZE, help="aerial tasks, ground points, UAVs, UGVs")
    ap.add_argument("--out", default=None, help="also write the table (summary.md) and the run (runs.jsonl) here")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    run = machine.start_run(args.out, "python bench/world_cost.py " + " ".join(argv or sys.argv[1:]), jobs=1)
    size = tuple(int(v) for v in args.size.split(","))
    drawn = [mission_instance(*size, SEED_BASE + k) for k in range(args.missions)]
    reference = [run_mission(*drawn[k], "none", k, sweep_settings("drl", OPTIONS, 0.0, False)).mission_s
                 for k in range(args.missions)]
    seeds = f"seeds {SEED_BASE}-{SEED_BASE + args.missions - 1}"
    lines = [f"U{size[0]}G{size[1]} {size[2]}-{size[3]}, {args.missions} missions a row ({seeds}), "
             f"drl {OPTIONS}, the planner node's defaults (reserve {BATTERY_RESERVE:.0%}, the watch); time against "
             f"the same missions undisturbed with no reserve and no watch", "",
             "| world | planner | missions losing a UAV | complete | time vs undisturbed (no loss) |",
             "|---|---|---|---|---|"]
    for name in args.presets.split(","):
        flown = [(PRESETS[name], name)]
        if not PRESETS[name].is_none:
            flown.insert(0, (steady(PRESETS[name]), f"{name}, steady"))
        for world, label in flown:
            for knows in (True, False):
                c = cell(drawn, reference, world, knows)
                who = "knows the world" if knows else "learns it (the defaults)"
                lines.append(f"| {label} | {who} | {c['losing']} | {c['complete']}/{args.missions} "
                             f"| {c['cost']:+.1%} |")
                print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "summary.md").write_text(text)
        machine.write_run(args.out, run)
    print(text)


if __name__ == "__main__":
    main()
