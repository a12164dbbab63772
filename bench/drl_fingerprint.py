"""Fingerprints of the learned planner's plans on seeded instances of the paper's sizes, so a speed
change can show it leaves them unchanged. One torch thread; the polish, the prefix re-sampling, the pair
search and the order-and-split search are off (searches after the sampling, whose deadlines depend on the
machine's speed), so only the decoder makes the plan.

Usage: PYTHONPATH=$PWD .venv/bin/python bench/drl_fingerprint.py > before.json   (then change, > after.json, diff)
"""
from __future__ import annotations

import hashlib
import json

import torch

CASES = [(15, 5, 1, 1), (45, 15, 2, 2), (75, 25, 4, 2), (45, 15, 2, 1)]
SEEDS = (10000, 10001, 10002)


def main() -> None:
    import os

    os.environ["COROUTE_TORCH_THREADS"] = "1"
    torch.set_num_threads(1)
    from coroute_ros.learning.planner import plan_drl
    from coroute_ros.problem.generator import generate

    out = {}
    for a, g, u, v in CASES:
        for seed in SEEDS:
            inst = generate(a, g, u, v, seed=seed)
            for decode, samples in (("greedy", 1), ("sample", 1024)):
                plan = plan_drl(inst, decode=decode, samples=samples, polish=0, resample=0, pairs=0, resplit=0)
                steps = json.dumps({k: [s.to_dict("uav") for s in seq] for k, seq in sorted(plan.uavs.items())})
                out[f"{inst.name}-{u}-{v}-{decode}"] = {"mission_s": round(plan.mission_time_s, 3),
                                                        "steps_sha": hashlib.sha1(steps.encode()).hexdigest()[:16]}
    print(json.dumps(out, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
