"""Replan latency of the pretrained sampling policy from mid-mission states (the target:
p95 <= 1 s for a U45G15-sized remaining mission on 2 cores), and its plan against re-sampling
offline from the same state with more samples.

Usage: .venv/bin/python bench/replan_latency.py [--count 20] [--samples 1024] [--team 2:1] [--burners 2]
       [--no-offline]
--burners N runs N CPU-bound processes beside it for the whole run (the budget must hold under load).
Each state freezes a greedy-construct mission of a U45G15 instance early (10-30 % of its length),
so the remaining mission is U45G15-sized; the 'online' replan is what the planner node runs
(plan_drl, the configured samples and time budget); 'offline' is plan_drl with 4x the samples.
"""
import argparse
import multiprocessing
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))

from builders import frozen_mid_mission  # noqa: E402
from coroute_ros.learning.planner import load_model, plan_drl  # noqa: E402
from coroute_ros.problem.generator import generate  # noqa: E402
from coroute_ros.simulation.simulator import simulate  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--budget", type=float, default=2.0, help="replan_time_budget (s)")
    ap.add_argument("--team", default="2:1")
    ap.add_argument("--burners", type=int, default=0, help="CPU-bound processes beside the replans")
    ap.add_argument("--no-offline", action="store_true", help="skip the 4x-samples reference plans")
    a = ap.parse_args()
    burners = [multiprocessing.Process(target=_burn, daemon=True) for _ in range(a.burners)]
    for b in burners:
        b.start()
    uavs, ugvs = map(int, a.team.split(":"))
    load_model()  # the node loads its model once at start
    latencies, online, offline = [], [], []
    for k in range(a.count):
        inst = generate(45, 15, uavs, ugvs, seed=20000 + k)
        mid, _ = frozen_mid_mission(inst, 0.1 + 0.2 * (k % 5) / 4)
        t0 = time.perf_counter()
        plan = plan_drl(mid, samples=a.samples, time_limit=a.budget, seed=k)
        latencies.append(time.perf_counter() - t0)
        assert simulate(mid, plan).feasible
        online.append(plan.mission_time_s / 60)
        if not a.no_offline:
            offline.append(plan_drl(mid, samples=4 * a.samples, seed=1000 + k).mission_time_s / 60)
    for b in burners:
        b.terminate()
    latencies.sort()
    p95 = latencies[min(len(latencies) - 1, int(round(0.95 * (len(latencies) - 1))))]
    print(f"U45G15 {a.team} mid-mission replans: {a.count}, samples {a.samples}, budget {a.budget} s, "
          f"{a.burners} CPU burner(s) beside")
    print(f"latency median {statistics.median(latencies):.3f} s, p95 {p95:.3f} s, max {latencies[-1]:.3f} s")
    print(f"mission time online {statistics.mean(online):.1f} min" + ("" if not offline else
          f", offline x4 samples {statistics.mean(offline):.1f} min (online/offline "
          f"{statistics.mean(online) / statistics.mean(offline):.3f})"))


def _burn():
    while True:
        pass


if __name__ == "__main__":
    main()
