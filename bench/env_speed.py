"""The batched environment alone: its time per step, and the mission time of each UGV assignment rule.

`step_speed`: env-only time per step (a random policy, whose own time is excluded) for one
instance x `samples` rows, U15G5 and U75G25, sortie and MF selection. `assign`: mean mission
time (min) of each assignment rule (learning/env.py) under the random and the nearest policy.

Usage: .venv/bin/python bench/env_speed.py [speed|assign] [torch threads, default 1]
"""
from __future__ import annotations

import sys
import time

import torch

from coroute_ros.learning.env import (
    CorouteEnv,
    nearest_policy,
    random_policy,
    run_policy,
)
from coroute_ros.learning.instance_batch import InstanceBatch


def step_speed(samples: int = 1024, repeats: int = 3) -> None:
    """Env-only time per step (random policy, whose time is excluded) for one instance x `samples`."""
    for aerial, ground in ((15, 5), (75, 25)):
        for selection in ("sortie", "mf"):
            batch = InstanceBatch.random(1, aerial, ground, 1, 1, torch.Generator().manual_seed(0))
            env = CorouteEnv(selection)
            gen = torch.Generator().manual_seed(0)
            best = None
            for _ in range(repeats):
                env_wall = env_cpu = 0.0
                s = env.reset(batch, samples)
                while not env.all_done(s):
                    action = random_policy(env.observe(s), gen)
                    w, c = time.perf_counter(), time.process_time()
                    s = env.step(s, action)
                    env.observe(s)
                    env_wall += time.perf_counter() - w
                    env_cpu += time.process_time() - c
                if best is None or env_cpu < best[1]:
                    best = (env_wall, env_cpu, s.steps)
            wall, cpu, steps = best
            print(f"U{aerial}G{ground} 1-1 {selection:6s} S={samples}: {steps} steps, env {wall:.3f} s wall "
                  f"({wall / steps * 1e3:.2f} ms/step), {cpu:.3f} s cpu ({cpu / steps * 1e3:.2f} ms/step)")


def compare_assignments(instances: int = 100, samples: int = 32) -> None:
    """Mean mission time (min) of each assignment rule under the random and the nearest policy."""
    teams = ((2, 2), (4, 2), (5, 3), (6, 4))
    sizes = ((15, 5), (45, 15))
    print(f"{instances} instances each; random: mean and best of {samples} samples; nearest: one greedy rollout")
    for selection in ("sortie", "mf"):
        for aerial, ground in sizes:
            for uavs, ugvs in teams:
                batch = InstanceBatch.random(instances, aerial, ground, uavs, ugvs, torch.Generator().manual_seed(1))
                row = []
                for rule in CorouteEnv.ASSIGNMENTS:
                    env = CorouteEnv(selection, rule)
                    gen = torch.Generator().manual_seed(2)
                    s = run_policy(env, batch, samples, lambda o: random_policy(o, gen))
                    c = env.cost(s).view(instances, samples) / 60
                    s1 = run_policy(env, batch, 1, lambda o: nearest_policy(batch, o))
                    c1 = env.cost(s1) / 60
                    row.append(f"{rule}: random {c.mean():7.1f} best {c.min(1).values.mean():6.1f} "
                               f"nearest {c1.mean():6.1f}")
                print(f"{selection:6s} U{aerial}G{ground} {uavs}-{ugvs}  " + " | ".join(row))


if __name__ == "__main__":
    torch.set_num_threads(int(sys.argv[2]) if len(sys.argv) > 2 else 1)
    if len(sys.argv) > 1 and sys.argv[1] == "assign":
        compare_assignments()
    else:
        step_speed()
