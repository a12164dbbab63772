"""`coroute bench`: smoke run end to end, resume, failures counted, clear errors, summary maths."""
import csv

import pytest

from coroute_ros.bench import runner, summary
from coroute_ros.bench.runner import parse_methods
from coroute_ros.bench.suites import SUITES, Config
from coroute_ros.cli.main import main
from coroute_ros.methods import registry
from coroute_ros.problem.errors import InputError
from coroute_ros.simulation.plan import Plan, visit


def broken_planner(inst, **_):
    """A plan that flies one task and never lands: the simulator must reject it."""
    return Plan(inst.name, {inst.team.uavs[0]: [visit(inst.tasks[-1].id)]}, {}, 0.0, {"method": "broken"})


def crashing_planner(inst, **_):
    raise RuntimeError("boom")


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_smoke_suite_end_to_end_and_resume(tmp_path, monkeypatch, capsys):
    out = tmp_path / "smoke"
    assert main(["bench", "--suite", "smoke", "--out", str(out), "--no-progress"]) == 0
    rows = _rows(out / "results.csv")
    suite = SUITES["smoke"]
    assert len(rows) == len(suite.configs) * suite.instances * 2
    assert {r["status"] for r in rows} == {"ok"}
    assert (out / "summary.md").read_text().count("| greedy-construct |") == 1
    assert list((out / "plots").glob("*.png"))
    printed = capsys.readouterr().out
    assert "Obj. (min)" in printed and "Win %" in printed

    calls = []
    monkeypatch.setattr(runner, "run_one", lambda *a, **k: calls.append(a) or {})
    assert main(["bench", "--suite", "smoke", "--out", str(out), "--no-progress"]) == 0
    assert calls == []  # everything was already in the CSV
    assert len(_rows(out / "results.csv")) == len(rows)
    assert "12 already in" in capsys.readouterr().err


def test_infeasible_and_crashing_planners_are_failures(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(registry.METHODS, "broken", ("test_bench", "broken_planner", {}))
    monkeypatch.setitem(registry.METHODS, "crash", ("test_bench", "crashing_planner", {}))
    out = tmp_path / "fail"
    code = main(["bench", "--suite", "smoke", "--instances", "2", "--methods", "greedy-construct,broken,crash",
                 "--configs", "1-1", "--out", str(out), "--no-progress"])
    assert code == 1
    rows = _rows(out / "results.csv")
    by = {m: [r for r in rows if r["method"] == m] for m in ("greedy-construct", "broken", "crash")}
    assert all(r["status"] == "ok" for r in by["greedy-construct"])
    assert [r["status"] for r in by["broken"]] == ["infeasible", "infeasible"]
    assert "final_recharge" in by["broken"][0]["message"] or "unvisited" in by["broken"][0]["message"]
    assert [r["status"] for r in by["crash"]] == ["error", "error"]
    assert "boom" in by["crash"][0]["message"]
    text = (out / "summary.md").read_text()
    assert "2/2 failed" in text
    stats = summary.compute(rows)
    s = stats["U6G4-uniform-1-1"]["methods"]
    assert s["broken"]["failed"] == 2 and s["broken"]["win"] == 0
    assert s["greedy-construct"]["win"] == 100


def test_unknown_method_is_a_clear_error(tmp_path, capsys):
    code = main(["bench", "--suite", "smoke", "--methods", "greedy-construct,no-such-planner",
                 "--out", str(tmp_path / "x"), "--no-progress"])
    assert code == 2
    err = capsys.readouterr().err
    assert "unknown method 'no-such-planner'" in err
    assert "Traceback" not in err
    assert not (tmp_path / "x" / "results.csv").exists()
    with pytest.raises(InputError):
        parse_methods("bilevel-gls:time_limit")


def test_unavailable_method_is_reported_in_one_line_and_not_recorded(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(registry.METHODS, "ghost", ("coroute_ros.no_such_module", "plan", {}))
    out = tmp_path / "u"
    code = main(["bench", "--suite", "smoke", "--instances", "1", "--methods", "greedy-construct,ghost",
                 "--configs", "1-1", "--out", str(out), "--no-progress"])
    assert code == 0
    err = capsys.readouterr().err
    assert "method ghost unavailable" in err and "Traceback" not in err
    assert {r["method"] for r in _rows(out / "results.csv")} == {"greedy-construct"}


def test_method_options_are_parsed():
    specs = parse_methods("greedy-construct,bilevel-gls:time_limit=5,drl:samples=1024:decode=sample")
    assert [s.method for s in specs] == ["greedy-construct", "bilevel-gls", "drl"]
    assert specs[1].options == {"time_limit": 5}
    assert specs[2].options == {"samples": 1024, "decode": "sample"}
    assert specs[2].label == "drl:samples=1024:decode=sample"
    assert parse_methods("bilevel-ts", time_limit=2.5)[0].options == {"time_limit": 2.5}


def test_summary_gap_and_win_rate_on_hand_rows(tmp_path):
    def row(k, m, v, status="ok"):
        return {"config": "U1G3-uniform-1-1", "group": "U1G3-uniform", "team": "1-1", "instance": str(k),
                "seed": str(k), "instance_name": f"i{k}", "method": m, "status": status,
                "mission_time_min": "" if v is None else str(v), "seconds": "1.0", "fallback": "", "message": ""}

    rows = [row(0, "a", 100), row(1, "a", 120), row(0, "b", 110), row(1, "b", 110)]
    s = summary.compute(rows)["U1G3-uniform-1-1"]["methods"]
    assert s["a"]["mean"] == pytest.approx(110) and s["b"]["mean"] == pytest.approx(110)
    assert s["a"]["win"] == 50 and s["b"]["win"] == 50
    assert s["a"]["gap"] == pytest.approx(0.0) and s["a"]["min"] == 100
    rows.append(row(2, "a", 90))
    rows.append(row(2, "b", None, "error"))
    s = summary.compute(rows)["U1G3-uniform-1-1"]["methods"]
    assert s["b"]["failed"] == 1 and s["a"]["win"] == pytest.approx(200 / 3)
    with open(tmp_path / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=runner.FIELDS)
        w.writeheader()
        w.writerows(rows)
    assert main(["bench", "--report", str(tmp_path)]) == 0
    assert (tmp_path / "summary.md").exists() and (tmp_path / "plots" / "U1G3-uniform.png").exists()


def test_suites_match_the_paper_experiments():
    names = {s: {c.name for c in SUITES[s].configs} for s in SUITES}
    assert len(names["table1"]) == 8 and "U45G15-uniform-4-2" in names["table1"]
    assert len(names["table2"]) == 8 and "U75G25-uniform-2-1" in names["table2"]
    assert names["table3"] == {"U75G25-uniform-5-3", "U75G25-uniform-6-4"}
    assert "U45G15-rayleigh-2-2" in names["table4"] and len(names["table4"]) == 8
    assert SUITES["table1"].instances == 100
    a = Config(15, 5, 1, 1).instance(3)
    b = Config(15, 5, 4, 2).instance(3)
    assert [t.to_dict() for t in a.tasks] == [t.to_dict() for t in b.tasks]  # same points for every team


def test_vehicle_report_ratios_by_hand(tmp_path):
    """Two vehicle sets, two instances: the means, ratios and per-size rows computed by hand."""
    from coroute_ros.bench import vehicle_report

    def row(group, config, k, method, minutes, status="ok"):
        return {"config": config, "group": group, "team": "2-1", "instance": k, "method": method, "status": status,
                "mission_time_min": minutes}

    rows = []
    for group, config, times in (("U15G5-uniform", "U15G5-uniform-2-1", ((100, 80, 60), (200, 120, 100))),
                                 ("U15G5-uniform-uav-14mps", "U15G5-uniform-uav-14mps-2-1", ((90, 60, 50), (110, 70,
                                                                                                            70)))):
        for k, (g, b, d) in enumerate(times):
            rows += [row(group, config, k, "greedy-construct", g), row(group, config, k, "bilevel-ts", b),
                     row(group, config, k, "drl:samples=1024", d)]
    rows.append(row("U15G5-uniform-uav-14mps", "U15G5-uniform-uav-14mps-2-1", 2, "drl:samples=1024", "", "infeasible"))
    t = {r["vehicles"]: r for r in vehicle_report.table(rows)}
    assert set(t) == {"paper", "uav-14mps"}
    assert t["paper"]["vs_bilevel"] == pytest.approx(80 / 100) and t["paper"]["vs_greedy"] == pytest.approx(80 / 150)
    assert t["uav-14mps"]["vs_bilevel"] == pytest.approx(60 / 65) and t["uav-14mps"]["failed"] == 1
    assert t["uav-14mps"]["per_instance"] == pytest.approx([50 / 60, 1.0])
    text = vehicle_report.markdown(vehicle_report.table(rows))
    assert "| U15G5 2-1 | the others (1) | 0.923 | 0.600 |" in text
    assert vehicle_report.plot(vehicle_report.table(rows), tmp_path / "v.png").stat().st_size > 1000
