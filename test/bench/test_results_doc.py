"""docs/RESULTS.md's generator and the run records behind it: every bench row names its run, every
run says where it ran, and a time is shown only with its machine."""
from __future__ import annotations

import json

from coroute_ros.bench import machine, results_doc
from coroute_ros.bench.runner import parse_methods, read_rows, run_bench
from coroute_ros.bench.suites import SUITES


def _smoke(out, command="coroute bench --suite smoke"):
    suite = SUITES["smoke"]
    return run_bench(suite.configs, 1, parse_methods("greedy-construct"), out, progress=False, command=command)


def test_a_run_is_recorded_with_its_machine_and_named_by_its_rows(tmp_path):
    out = tmp_path / "table1"
    counts = _smoke(out, "coroute bench --suite smoke --instances 1")
    assert counts["ran"] == 2
    runs = machine.read_runs(out)
    assert len(runs) == 1
    (rid, rec), = runs.items()
    assert rec["command"] == "coroute bench --suite smoke --instances 1" and rec["rows"] == 2
    assert rec["machine"]["cpu"] == machine.cpu_model() and rec["machine"]["cores"] >= 1
    assert rec["machine"]["jobs"] == 1 and rec["date"] == rid[:10]
    assert {r["run"] for r in read_rows(out / "results.csv")} == {rid}
    assert rec["machine"]["cpu"] in machine.describe(rec)
    # a rerun with nothing left to do records no run
    assert _smoke(out)["ran"] == 0 and len(machine.read_runs(out)) == 1


def test_the_page_states_commands_and_machines_and_shows_times_only_with_a_machine(tmp_path):
    root = tmp_path / "bench" / "results"
    _smoke(root / "table1", "coroute bench --suite smoke --out X")
    text = results_doc.build(root)
    assert text.startswith("# Results") and "## Summary" in text
    assert "coroute bench --suite smoke --out X" in text and machine.cpu_model() in text
    assert " s)" in text  # seconds, beside a recorded machine
    assert (root / "table1" / "summary.md").read_text().count(machine.cpu_model()) == 1

    # the same rows from a run whose CPU model was never written down: no seconds
    path = root / "table1" / "runs.jsonl"
    rec = json.loads(path.read_text())
    rec["machine"]["cpu"] = None
    path.write_text(json.dumps(rec) + "\n")
    text = results_doc.build(root)
    assert "Seconds per instance are not shown" in text and "whose CPU model was not recorded" in text
    section = text.split("## Paper Table 1", 1)[1]
    assert " s)" not in section


def test_the_readme_tables_are_rewritten_between_their_markers(tmp_path):
    root = tmp_path / "bench" / "results"
    suite = SUITES["table1"]
    run_bench(suite.configs[:1], 1, parse_methods("greedy-construct,drl-greedy"), root / "table1", progress=False,
              command="coroute bench --suite table1 --instances 1")
    dist = root / results_doc.DISTURBANCES
    dist.mkdir(parents=True)
    (dist / "title.txt").write_text("U15G5 2-1, a planner, 2 missions a cell\n")
    (dist / "summary.md").write_text(
        "t\n\n| world | reserve | watch | complete | missions losing a UAV | time vs undisturbed (no loss) |\n"
        "|---|---|---|---|---|---|\n| windy | 3% | on | 2/2 | 0 | +30.1% |\n| windy | 0% | off | 0/2 | 2 | +nan% |\n")
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{results_doc.README_BEGIN}\nold\n{results_doc.README_END}\nmiddle\n"
                      f"{results_doc.DIST_BEGIN}\nold\n{results_doc.DIST_END}\nend\n")
    doc = tmp_path / "RESULTS.md"
    assert results_doc.write(root, doc, readme) == [doc, readme]
    text = readme.read_text()
    assert text.startswith("intro\n") and text.endswith("end\n") and "old" not in text
    assert "| U15G5 1-1 | 1 |" in text and "coroute bench --suite table1 --instances 1" in text
    assert "| windy | 3% | on (the defaults) | 0 of 2 | +30.1% |" in text
    assert "| windy | 0% | off | 2 of 2 | - |" in text
    assert "U15G5 2-1, a planner, 2 missions a cell" in text
    page = doc.read_text()
    assert "windy world, with the defaults (3% reserve, the watch on): 0 missions of 2 lose a UAV" in page


def test_a_scripts_table_is_shown_as_written_with_its_run_and_its_windy_rows_as_headline(tmp_path):
    root = tmp_path / "bench" / "results"
    folder = root / "world_cost"
    folder.mkdir(parents=True)
    (folder / "summary.md").write_text(
        "U15G5 2-1, 2 missions a row\n\n| world | planner | missions losing a UAV | complete | time vs undisturbed "
        "(no loss) |\n|---|---|---|---|---|\n| none | knows the world | 0 | 2/2 | +4.0% |\n"
        "| windy, steady | knows the world | 0 | 2/2 | +9.1% |\n"
        "| windy | learns it (the defaults) | 0 | 2/2 | +34.6% |\n")
    machine.write_run(folder, machine.start_run(folder, "python bench/world_cost.py --missions 2", jobs=1))
    text = results_doc.build(root)
    section = text.split("## What a disturbed world itself costs (`world_cost`)", 1)[1]
    assert "| none | knows the world | 0 | 2/2 | +4.0% |" in section  # the table as the script wrote it
    assert "Command: `python bench/world_cost.py --missions 2`" in section and machine.cpu_model() in section
    assert ("**Headline:** windy, steady, the planner that knows the world: +9.1%; windy, the planner that learns "
            "it (the defaults): +34.6%.") in section
