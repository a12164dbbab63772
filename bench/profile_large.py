"""Where DRL(1024) spends its time and memory on large missions (suite `large`).

One instance per call, in this process; prints one JSON line: seconds of each phase (batch tables,
encoder, sampling, plan export, polish, simulate), the whole planner call, its mission time, and the
process's peak resident memory. Run each configuration in its own process so peaks do not mix:

Usage: PYTHONPATH=$PWD .venv/bin/python bench/profile_large.py --tasks 300 --ground 60 --uavs 8 --ugvs 5 \
        --roads grid:8x8 --seed 10000 [--threads 2] [--cprofile out.prof]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import time

import torch


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, required=True)
    ap.add_argument("--ground", type=int, required=True)
    ap.add_argument("--uavs", type=int, required=True)
    ap.add_argument("--ugvs", type=int, required=True)
    ap.add_argument("--roads", default="grid:8x8")
    ap.add_argument("--seed", type=int, default=10000)
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--candidates", default=0, type=int,
                    help="K nearest allowed visits scored per step (0, the default: every action)")
    ap.add_argument("--phases", action="store_true", help="also time each phase separately (a second run)")
    ap.add_argument("--cprofile", default=None, help="write a cProfile of the planner call here")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    os.environ["COROUTE_TORCH_THREADS"] = str(args.threads)

    from coroute_ros.learning.planner import load_model, plan_drl
    from coroute_ros.problem.generator import generate
    from coroute_ros.simulation.simulator import simulate

    inst = generate(args.tasks, args.ground, args.uavs, args.ugvs, seed=args.seed, roads=args.roads)
    load_model(None)
    out = {"instance": inst.name, "team": f"{args.uavs}-{args.ugvs}", "threads": args.threads,
           "candidates": args.candidates, "load_avg_1min": round(os.getloadavg()[0], 2)}
    t0, c0 = time.perf_counter(), time.process_time()
    if args.cprofile:
        import cProfile

        prof = cProfile.Profile()
        plan = prof.runcall(plan_drl, inst, samples=args.samples, candidates=args.candidates)
        prof.dump_stats(args.cprofile)
    else:
        plan = plan_drl(inst, samples=args.samples, candidates=args.candidates)
    out["seconds"] = round(time.perf_counter() - t0, 3)
    out["cpu_s"] = round(time.process_time() - c0, 3)
    result = simulate(inst, plan)
    out["feasible"] = result.feasible
    out["mission_min"] = round(result.mission_time_s / 60, 2)
    out["polished_from_min"] = round(plan.planner.get("polished_from_s", float("nan")) / 60, 2)
    out["fallback"] = plan.planner.get("fallback", "")
    out["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    if args.phases:
        out.update(_phases(inst, args.samples))
    print(json.dumps(out))


def _phases(inst, samples: int) -> dict:
    from coroute_ros.heuristics.polish import polish
    from coroute_ros.learning.decoding import decode
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.instance_batch import InstanceBatch
    from coroute_ros.learning.planner import default_chunk, load_model
    from coroute_ros.simulation.simulator import simulate

    policy, _ = load_model(None)
    env = CorouteEnv(assignment="earliest" if len(inst.team.ugvs) > 1 else "proximity")
    t = time.perf_counter()
    batch = InstanceBatch.from_instances([inst])
    phases = {"batch_s": time.perf_counter() - t}
    n = batch.num_nodes
    chunk = default_chunk(n)
    with torch.inference_mode():
        t = time.perf_counter()
        policy.encode(batch)
        phases["encode_s"] = time.perf_counter() - t
    t = time.perf_counter()
    _, plans, info = decode(policy, env, batch, "sample", samples, False, chunk, torch.Generator().manual_seed(0))
    phases["decode_s"] = time.perf_counter() - t
    plan = plans[0]
    t = time.perf_counter()
    result = simulate(inst, plan)
    phases["simulate_s"] = time.perf_counter() - t
    plan.mission_time_s = result.mission_time_s
    t = time.perf_counter()
    polish(inst, plan, time.perf_counter() + 60.0, 0, rounds=0)
    phases["polish_one_descent_s"] = time.perf_counter() - t
    phases["chunk"] = chunk
    return {k: round(v, 3) if isinstance(v, float) else v for k, v in phases.items()}


if __name__ == "__main__":
    main()
