"""The polish's perturbation, compared in one run (docs/PLANNERS.md, what a longer budget buys): drl at
its default budget on the first table-1 missions of each team, with the iterated search's perturbation
random relocations alone, a ruin and recreate alone, or either at even odds (the planner's).

The variants alternate per mission (A B, then B A) so both see the same machine load; a mission's
plans differ only through the perturbation, since everything else in the pipeline is seeded.

Usage: python bench/perturbation_ab.py [--instances 20] [--variants relocations,either]
                                       [--teams 15,5,2,1 45,15,4,2 ...]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import coroute_ros.heuristics.polish as polish  # noqa: E402
from coroute_ros.methods.registry import plan as plan_method  # noqa: E402
from coroute_ros.problem.generator import generate  # noqa: E402

SEED0 = 10000
VARIANTS = {"relocations": polish.RELOCATIONS, "ruin": polish.RUIN, "either": polish.kick}
TEAMS = ("15,5,1,1", "15,5,2,1", "15,5,2,2", "15,5,4,2", "45,15,1,1", "45,15,2,1", "45,15,2,2", "45,15,4,2")


def compare(team: tuple, instances: int, names: list) -> dict:
    """name -> (mission times in min, seconds) over the missions, each mission planned by every variant."""
    out = {k: ([], []) for k in names}
    for i in range(instances):
        inst = generate(*team, seed=SEED0 + i)
        for name in (names if i % 2 == 0 else names[::-1]):
            polish.kick = VARIANTS[name]
            t = time.perf_counter()
            plan = plan_method(inst, "drl")
            out[name][1].append(time.perf_counter() - t)
            out[name][0].append(plan.mission_time_s / 60)
    polish.kick = VARIANTS["either"]
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=20)
    ap.add_argument("--variants", default="relocations,either")
    ap.add_argument("--teams", nargs="*", default=list(TEAMS), help="aerial,ground,uavs,ugvs each")
    args = ap.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    names = args.variants.split(",")
    for spec in args.teams:
        team = tuple(int(x) for x in spec.split(","))
        got = compare(team, args.instances, names)
        means = {k: statistics.fmean(v[0]) for k, v in got.items()}
        cells = ", ".join(f"{k} {means[k]:.2f} min ({statistics.fmean(got[k][1]):.2f} s)" for k in names)
        change = f"{100 * (means[names[-1]] / means[names[0]] - 1):+.2f} %" if len(names) > 1 else ""
        print(f"U{team[0]}G{team[1]} {team[2]}-{team[3]}: {cells}; {names[-1]} against {names[0]} {change}", flush=True)


if __name__ == "__main__":
    main()
