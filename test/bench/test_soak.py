"""Soak, bounded (bench/soak.py is the long one): hundreds of task insertions and dozens of team
changes in one mission, replanned with greedy-construct by the mission model (no ROS). The mission
completes and checks, memory stays within a generous bound and replan latency shows no trend beyond a
generous factor. The bounds are loose on purpose (shared, busy CPUs); they catch leaks and
super-linear growth, not noise."""
import math

from coroute_ros.bench.soak import run_soak


def test_soak_memory_flat_latency_bounded():
    res = run_soak(insertions=300, team_changes=30, seed=1, wall_limit_s=60.0)
    s = res.summary()
    assert res.complete and res.feasible, (s, res.failures[:3])
    assert res.inserted == 300 and res.team_changes == 30 and res.failed_replans == 0, s
    assert s["replans"] >= 100
    assert s["open_tasks_max"] <= 30  # the problem each replan solves stays the same size
    if not math.isnan(s["rss_start_mb"]):
        assert s["rss_max_mb"] - s["rss_start_mb"] < 40.0, s
    # the mission grows to ~320 tasks: the whole-mission check grows with it, but not without bound
    assert s["latency_last_quarter_median_s"] <= 10 * s["latency_first_quarter_median_s"] + 0.1, s
