"""Seconds per instance of a planner on a map scenario, as wall time and as the process's CPU time.

On a shared machine wall time measures the neighbours too; with one torch thread, CPU time is what
the plan costs one otherwise idle core. Every plan is checked by the simulator.

Usage: .venv/bin/python bench/map_timing.py --map bench/results/map_helsinki/helsinki.json \
        --model models/coroute_drl_helsinki.pt --instances 20 > bench/results/map_helsinki/timing.csv
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import torch


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--map", required=True)
    p.add_argument("--model", default=None)
    p.add_argument("--samples", type=int, default=1024)
    p.add_argument("--instances", type=int, default=20)
    p.add_argument("--seed-base", type=int, default=10000)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    from coroute_ros.maps.roads_file import RoadMap
    from coroute_ros.maps.scenario import generate_on_map
    from coroute_ros.methods.registry import plan
    from coroute_ros.simulation.simulator import simulate
    road_map = RoadMap.load(a.map)
    warm = generate_on_map(road_map, 45, 15, 2, 1, "uniform", 1)
    plan(warm, "drl", samples=a.samples, model=a.model)  # load the model once, outside the timings
    print("seed,mission_time_min,wall_s,cpu_s,feasible,load1")
    walls, cpus = [], []
    for k in range(a.instances):
        inst = generate_on_map(road_map, 45, 15, 2, 1, "uniform", a.seed_base + k)
        w0, c0 = time.perf_counter(), time.process_time()
        result_plan = plan(inst, "drl", samples=a.samples, model=a.model)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        r = simulate(inst, result_plan)
        walls.append(wall)
        cpus.append(cpu)
        print(f"{a.seed_base + k},{r.mission_time_s / 60:.3f},{wall:.3f},{cpu:.3f},{r.feasible},"
              f"{os.getloadavg()[0]:.2f}", flush=True)
    print(f"# wall median {statistics.median(walls):.3f} max {max(walls):.3f}; "
          f"cpu median {statistics.median(cpus):.3f} max {max(cpus):.3f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
