"""The linear recharge model through every planner: mean mission time of the
same seeded instances under `fixed` and `linear` recharges, every plan checked by the simulator.

Usage: PYTHONPATH=. .venv/bin/python bench/linear_recharge.py [--count 10] [--min-s 120]
"""
import argparse
import dataclasses
import statistics
import sys

import torch

from coroute_ros.methods.registry import plan
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import Instance
from coroute_ros.simulation.simulator import simulate

METHODS = (("greedy-construct", {}), ("drl", {"samples": 1024}), ("bilevel-ts", {"time_limit": 2.0}))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--min-s", type=float, default=120.0, help="recharge_min_s of the linear model")
    a = ap.parse_args()
    torch.set_num_threads(1)
    for aerial, ground, uavs, ugvs in ((15, 5, 2, 1), (45, 15, 2, 1)):
        for method, opts in METHODS:
            means, fallbacks = {}, 0
            for model in ("fixed", "linear"):
                times = []
                for k in range(a.count):
                    inst = generate(aerial, ground, uavs, ugvs, seed=10000 + k)
                    params = dataclasses.replace(inst.params, recharge_model=model, recharge_min_s=a.min_s)
                    inst = Instance.from_dict({**inst.to_dict(), "params": params.to_dict()})
                    p = plan(inst, method, seed=k, **opts)
                    r = simulate(inst, p)
                    assert r.feasible, (method, model, r.violations[:1])
                    fallbacks += "fallback" in p.planner
                    times.append(r.mission_time_s / 60)
                means[model] = statistics.mean(times)
            print(f"U{aerial}G{ground} {uavs}-{ugvs} {method:16s} fixed {means['fixed']:7.2f} min  linear "
                  f"{means['linear']:7.2f} min  ({100 * (means['linear'] / means['fixed'] - 1):+.1f} %), "
                  f"fallbacks {fallbacks}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
