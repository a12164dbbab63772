"""The disturbance suite (coroute_ros/bench/disturbances.py) on two small missions: one row a
mission and cell, the summary's time cost recomputed from those rows, and the plot."""
import csv
import statistics

from coroute_ros.bench.disturbances import sweep
from coroute_ros.bench.suites import Config


def test_the_suite_writes_a_row_a_mission_and_a_summary_that_the_rows_make(tmp_path):
    text = sweep(Config(8, 4, 1, 1), 2, "greedy-construct", {}, tmp_path, presets=("none", "windy"),
                 reserves=(0.03,))
    with open(tmp_path / "disturbances.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 1 * 2 * 2  # worlds x reserves x watch x missions
    assert {(r["preset"], r["watch"]) for r in rows} == {("none", "0"), ("none", "1"), ("windy", "0"), ("windy", "1")}
    lines = [line for line in text.splitlines() if line.startswith("| none") or line.startswith("| windy")]
    assert len(lines) == 4
    cell = [r for r in rows if (r["preset"], r["watch"]) == ("none", "1")]
    safe = [r for r in cell if r["complete"] == "1" and r["uavs_lost"] == "0"]
    cost = statistics.mean(float(r["mission_min"]) / float(r["undisturbed_min"]) - 1 for r in safe)
    assert f"| {cost:+.1%} |" in next(line for line in lines if line.startswith("| none | 3% | on"))
    assert all(r["uavs_lost"] == "0" and r["complete"] == "1" for r in cell)  # nothing disturbs the model
    assert (tmp_path / "disturbances.png").stat().st_size > 10000  # one reserve: bars a world
