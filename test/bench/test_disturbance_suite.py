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


def test_a_sweep_cut_short_resumes_with_the_missions_it_lacks(tmp_path, monkeypatch):
    from coroute_ros.bench import disturbances

    args = (Config(8, 4, 1, 1), 2, "greedy-construct", {}, tmp_path)
    sweep(*args, presets=("none",), reserves=(0.03,))
    with open(tmp_path / "disturbances.csv", newline="") as fh:
        full = list(csv.DictReader(fh))
    # cut short: the last row half written, as a kill would leave it
    text = (tmp_path / "disturbances.csv").read_text().splitlines(keepends=True)
    (tmp_path / "disturbances.csv").write_text("".join(text[:-1]) + text[-1][:8])
    flown = []
    real = disturbances.run_mission

    def counted(inst, new_tasks, preset, seed, settings, plan_fn=None):
        flown.append((preset, settings.watch, seed))
        return real(inst, new_tasks, preset, seed, settings, plan_fn)

    monkeypatch.setattr(disturbances, "run_mission", counted)
    sweep(*args, presets=("none", "windy"), reserves=(0.03,))
    with open(tmp_path / "disturbances.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows[:3] == full[:3]  # the whole rows kept as they were
    assert len(rows) == 8 and len({(r["preset"], r["watch"], r["mission"]) for r in rows}) == 8
    # the cut row again, then windy's four cells; the undisturbed references read back from the rows
    assert flown == [("none", True, 1)] + [("windy", w, k) for w in (False, True) for k in (0, 1)]


def test_the_command_says_how_many_missions_a_rerun_keeps(tmp_path, capsys):
    from coroute_ros.cli.main import main

    args = ["bench", "--suite", "disturbances-defaults", "--configs", "U15G5", "--instances", "1", "--methods",
            "greedy-construct", "--out", str(tmp_path), "--no-progress"]
    assert main(args) == 0
    assert "already in" not in capsys.readouterr().err
    assert main(args) == 0
    # four worlds x the watch off and on, one mission each, kept
    assert "8 missions already in" in capsys.readouterr().err
