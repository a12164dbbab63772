"""Soak: a long mission with hundreds of task insertions and dozens of team changes; shows whether
the planner's memory stays flat and its replan latency grows.

Usage:
  .venv/bin/python bench/soak.py [--insertions 600] [--team-changes 60] [--out bench/results/soak]
  .venv/bin/python bench/soak.py --ros [--wall 240]     # the real planner and mock fleet nodes over DDS

Default mode: the planner's mission model and the simulated fleet in this process (no ROS), replanned
with greedy-construct at every recharge event, the same code the planner node runs; RSS is this
process's (/proc/self/status). `--ros`: the planner node and the mock fleet as processes on a
private domain, tasks and team changes sent over the topics; RSS is the planner process's
(/proc/<pid>/status), latency the planner's own `last_replan_latency_s`.
Writes soak.csv (one row per replan), soak.png (RSS and latency against the replan number) and
summary.json into --out, and prints the summary.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import random
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coroute_ros.bench.soak import SoakResult, rss_mb, run_soak  # noqa: E402
from coroute_ros.ros.processes import stop_processes  # noqa: E402


def proc_rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


def run_ros(insertions: int, team_changes: int, wall_s: float, seed: int, out: Path) -> SoakResult:
    """The planner and the mock fleet as processes; tasks and team changes over DDS."""
    domain = 1 + (os.getpid() * 7 + 29) % 100
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
    import rclpy

    from coroute_ros.ros import interfaces
    from coroute_ros.ros.client import Client

    py = sys.executable
    logs = [open(out / n, "w") for n in ("planner.log", "fleet.log")]
    planner = subprocess.Popen([py, "-m", "coroute_ros.ros.planner_node", "--ros-args", "-p",
                                "method:=greedy-construct",
                                "-p", "scenario:=U15G6-uniform-s0", "-p", "status_period:=0.5"],
                               cwd=ROOT, env=env, stdout=logs[0], stderr=subprocess.STDOUT)
    fleet = subprocess.Popen([py, "-m", "coroute_ros.ros.mock_fleet_node", "--ros-args", "-p", "speedup:=1500.0",
                              "-p", "ack_timeout:=5.0"], cwd=ROOT, env=env, stdout=logs[1], stderr=subprocess.STDOUT)
    rclpy.init(args=[])
    node = Client("coroute_soak", follow=(interfaces.STATUS, interfaces.FLEET_STATE))
    res = SoakResult()
    rnd = random.Random(seed)
    t0 = time.perf_counter()
    try:
        assert node.wait_for(lambda: (node.status or {}).get("revision") and node.wait_planner(0.0), 60.0)
        from coroute_ros.problem.generator import generate

        base = generate(15, 6, 2, 1, seed=0)
        ground = [t for t in base.tasks if t.is_ground]
        reach = 0.4 * base.params.range_m
        n_uav, n_ugv, last_rev = 2, 1, 0
        batches, team_rev = 0, None
        team_every = max(1, (insertions // 3) // max(1, team_changes))
        while time.perf_counter() - t0 < wall_s and (res.inserted < insertions or res.team_changes < team_changes):
            node.spin_for(0.2)
            st = node.status
            idle = st.get("pending_changes", 0) == 0 and not st.get("planning")
            if idle and st.get("remaining", 0) < 20 and res.inserted < insertions:
                tasks = []
                for _ in range(3):
                    g = rnd.choice(ground)
                    a, r = rnd.uniform(0, 2 * math.pi), reach * math.sqrt(rnd.random())
                    tasks.append({"id": f"s{res.inserted + len(tasks)}", "kind": "aerial",
                                  "x": g.x + r * math.cos(a), "y": g.y + r * math.sin(a)})
                v = node.send("tasks", json.dumps({"op": "add", "tasks": tasks}), 5.0)
                res.inserted += len(tasks) if v["accepted"] else 0
                batches += 1
            if idle and res.team_changes < team_changes and st.get("revision") != team_rev and (
                    batches >= team_every * (res.team_changes + 1) or res.inserted >= insertions):
                team_rev = st.get("revision")
                kind = ("uavs", "ugvs")[res.team_changes % 4 // 2]
                names = st["team"][kind]
                lo, hi = (2, 4) if kind == "uavs" else (1, 3)
                grow = (res.team_changes % 2 == 0 and len(names) < hi) or len(names) <= lo
                if grow:
                    name = f"uav{n_uav}" if kind == "uavs" else f"ugv{n_ugv}"
                    n_uav, n_ugv = (n_uav + 1, n_ugv) if kind == "uavs" else (n_uav, n_ugv + 1)
                    text = json.dumps({"op": "add", kind: [name]})
                else:
                    text = json.dumps({"op": "remove", kind: [names[0]]})
                if node.send("team", text, 5.0)["accepted"]:
                    res.team_changes += 1
            if st.get("revision", 0) != last_rev and st.get("last_replan_latency_s") is not None:
                last_rev = st["revision"]
                res.rows.append({"replan": last_rev - 1, "sim_t": st["t"], "latency_s": st["last_replan_latency_s"],
                                 "plan_s": math.nan, "bookkeeping_s": math.nan, "rss_mb": proc_rss_mb(planner.pid),
                                 "tasks": st["tasks"], "open": st["remaining"], "uavs": len(st["team"]["uavs"]),
                                 "ugvs": len(st["team"]["ugvs"])})
                print(f"revision {last_rev}: {res.rows[-1]['latency_s'] * 1000:.1f} ms, "
                      f"{res.rows[-1]['rss_mb']:.1f} MB, {st['tasks']} tasks", flush=True)
        res.stopped = ("" if res.inserted >= insertions and res.team_changes >= team_changes
                       else f"wall limit {wall_s:.0f} s")
        res.complete = planner.poll() is None  # the planner is still alive
        res.feasible = None
    finally:
        node.destroy_node()
        rclpy.shutdown()
        stop_processes((planner, fleet), logs)
    res.wall_s = time.perf_counter() - t0
    return res


def write(res: SoakResult, out: Path, title: str) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    keys = ["replan", "sim_t", "latency_s", "plan_s", "bookkeeping_s", "rss_mb", "tasks", "open", "uavs", "ugvs"]
    with open(out / "soak.csv", "w", newline="") as f:
        w = csv.DictWriter(f, keys)
        w.writeheader()
        for r in res.rows:
            w.writerow({k: r.get(k) for k in keys})
    s = res.summary()
    (out / "summary.json").write_text(json.dumps(s, indent=1))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        x = [r["replan"] for r in res.rows]
        a1.plot(x, [r["rss_mb"] for r in res.rows], color="tab:blue")
        a1.set_ylabel("RSS (MB)")
        a1.set_title(title)
        a2.plot(x, [r["latency_s"] * 1000 for r in res.rows], ".", ms=3, color="tab:orange", label="replan")
        if not all(math.isnan(r["bookkeeping_s"]) for r in res.rows):
            a2.plot(x, [r["bookkeeping_s"] * 1000 for r in res.rows], ".", ms=2, color="tab:gray",
                    label="bookkeeping (prepare + accept)")
        a2.set_ylabel("latency (ms)")
        a2.set_xlabel("replan")
        a2.legend()
        ax3 = a2.twinx()
        ax3.plot(x, [r["tasks"] for r in res.rows], color="tab:green", lw=0.8)
        ax3.set_ylabel("tasks in the mission", color="tab:green")
        fig.tight_layout()
        fig.savefig(out / "soak.png", dpi=110)
    except ImportError:
        print("matplotlib missing: no soak.png", file=sys.stderr)
    return s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--insertions", type=int, default=600)
    ap.add_argument("--team-changes", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wall", type=float, default=600.0, help="wall-clock limit (s)")
    ap.add_argument("--ros", action="store_true", help="run the planner and mock fleet nodes over DDS")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "soak"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.ros:
        res = run_ros(a.insertions, a.team_changes, a.wall, a.seed, out)
        title = f"planner node soak: {res.inserted} insertions, {res.team_changes} team changes"
    else:
        print(f"RSS at start: {rss_mb():.1f} MB", flush=True)
        res = run_soak(a.insertions, a.team_changes, seed=a.seed, wall_limit_s=a.wall)
        title = f"mission model soak: {res.inserted} insertions, {res.team_changes} team changes"
    s = write(res, out, title)
    print(json.dumps(s, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
