"""How fast a command's result comes back (the target: within 0.2 s of publishing on an idle
machine): a planner process over localhost DDS, a client that publishes task and team messages
(queued, unchanged, refused in turn) and times each one's result on coroute/results.

Usage: .venv/bin/python bench/result_latency.py [--count 60] [--domain-id 87]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=60)
    ap.add_argument("--domain-id", type=int, default=87)
    a = ap.parse_args()
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(a.domain_id))
    planner = subprocess.Popen([sys.executable, "-m", "coroute_ros.ros.planner_node", "--ros-args", "-p",
                                "method:=greedy-construct", "-p", "scenario:=U45G15-uniform-s0"], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    import rclpy
    from std_msgs.msg import String

    from coroute_ros.ros.client import Client
    from coroute_ros.ros.processes import stop_processes
    rclpy.init(args=[])
    node = Client("coroute_bench_results")
    latencies = {"queued": [], "unchanged": [], "refused": []}
    try:
        assert node.wait_for(lambda: (node.status or {}).get("revision") == 1 and node.wait_planner(0.0), 60.0)
        for k in range(a.count):
            kind = ("queued", "unchanged", "refused")[k % 3]
            task = {"id": f"n{k // 3}", "kind": "aerial", "x": 7000.0 + 10 * (k // 3), "y": 9000.0}
            if kind == "refused":
                task = {**task, "x": float("nan")}
            rid = f"bench-{k}"
            msg = String(data=json.dumps({"op": "add", "tasks": [task], "request_id": rid}, allow_nan=True))
            t0 = time.perf_counter()
            node.pub_tasks.publish(msg)
            assert node.wait_for(lambda: node.result_for(rid) is not None, 5.0), f"no result for {rid}"
            latencies[kind].append(time.perf_counter() - t0)
            assert node.result_for(rid)["status"] == kind, node.result_for(rid)
            node.spin_for(0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        stop_processes([planner])
    every = sorted(x for v in latencies.values() for x in v)
    p95 = every[min(len(every) - 1, int(round(0.95 * (len(every) - 1))))]
    print(f"results of {len(every)} task messages (queued / unchanged / refused in turn), planner over localhost DDS")
    print(f"latency median {statistics.median(every) * 1000:.1f} ms, p95 {p95 * 1000:.1f} ms, "
          f"max {every[-1] * 1000:.1f} ms")
    for kind, v in latencies.items():
        print(f"  {kind}: median {statistics.median(v) * 1000:.1f} ms")


if __name__ == "__main__":
    main()
