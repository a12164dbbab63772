"""The `coroute` command line: generate, plan, check, show; exit codes 0 / 1 / 2, one-line errors."""
import json
import subprocess
import sys

import pytest

from builders import plan_doc, tiny_doc
from coroute_ros.cli.main import main


def coroute(*args):
    proc = subprocess.run([sys.executable, "-m", "coroute_ros", *map(str, args)], capture_output=True, text=True)
    return proc.returncode, proc.stdout, proc.stderr


def test_generate_plan_check_show(tmp_path):
    inst, plan, png = tmp_path / "i.json", tmp_path / "p.json", tmp_path / "routes.png"
    assert main(["generate", "--tasks", "15", "--ground", "5", "--uavs", "2", "--ugvs", "1", "--seed", "7",
                 "-o", str(inst)]) == 0
    assert main(["plan", str(inst), "--method", "greedy-construct", "-o", str(plan)]) == 0
    doc = json.loads(plan.read_text())
    assert doc["schema"] == "coroute.plan/1" and doc["planner"]["method"] == "greedy-construct"
    assert "arrive_s" in doc["uavs"]["uav0"][0]
    code, out, _ = coroute("check", inst, plan)
    assert code == 0 and "feasible" in out and f"{doc['mission_time_s'] / 60:.2f} min" in out
    assert main(["show", str(inst), str(plan), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_generate_count_writes_a_folder(tmp_path):
    assert main(["generate", "--tasks", "5", "--ground", "3", "--count", "3", "--seed", "4", "-o",
                 str(tmp_path / "set")]) == 0
    names = sorted(p.name for p in (tmp_path / "set").iterdir())
    assert names == [f"U5G3-uniform-s{s}.json" for s in (4, 5, 6)]


def write(path, doc):
    path.write_text(json.dumps(doc))
    return path


def test_check_exit_codes(tmp_path):
    inst = write(tmp_path / "i.json", tiny_doc(aerial=()))
    good = plan_doc({"uav0": [{"visit": "g1"}, {"recharge": "g0", "ugv": "ugv0"}]},
                    {"ugv0": [{"recharge": "g0", "uav": "uav0"}]}, mission_time_s=500.0)
    code, out, _ = coroute("check", inst, write(tmp_path / "good.json", good))
    assert code == 0, out
    off = dict(good, mission_time_s=500.5)
    code, out, _ = coroute("check", inst, write(tmp_path / "off.json", off))
    assert code == 1 and "mission_time" in out
    broken = plan_doc({"uav0": [{"visit": "g1"}]}, {})
    code, out, _ = coroute("check", inst, write(tmp_path / "broken.json", broken))
    assert code == 1 and "final_recharge" in out and "uav0" in out


@pytest.mark.parametrize("instance_doc,plan_text,needle", [
    ({"schema": "nope"}, "{}", "schema"),
    (tiny_doc(), "{oops", "not valid JSON"),
    (tiny_doc(), json.dumps({"schema": "coroute.plan/1", "uavs": {"uav0": [{"fly": "a0"}]}}), "uavs.uav0[0]"),
])
def test_unreadable_input_exits_2_with_one_line(tmp_path, instance_doc, plan_text, needle):
    inst = write(tmp_path / "i.json", instance_doc)
    plan = tmp_path / "p.json"
    plan.write_text(plan_text)
    code, out, err = coroute("check", inst, plan)
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bad_arguments_exit_2(tmp_path):
    code, _, err = coroute("generate", "--tasks", "5", "--ground", "99", "-o", tmp_path / "x.json")
    assert code == 2 and "ground" in err and "Traceback" not in err
    code, _, err = coroute("plan", tmp_path / "missing.json", "--method", "greedy-construct")
    assert code == 2 and "cannot read" in err


def test_generate_with_a_named_vehicle_set(tmp_path, capsys):
    import json

    out = tmp_path / "v.json"
    assert main(["generate", "--tasks", "6", "--ground", "4", "--vehicles", "battery-1.5x", "-o", str(out)]) == 0
    params = json.loads(out.read_text())["params"]
    assert params["uav_battery_j"] == 1.5 * 287700.0 and params["uav_speed"] == 10.0
    assert main(["generate", "--tasks", "6", "--ground", "4", "--vehicles", "rocket", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--vehicles" in err[0] and "battery-0.7x" in err[0]


def test_plan_with_lower_bound_prints_the_bound_beside_its_plan(tmp_path, capsys):
    inst, plan = tmp_path / "i.json", tmp_path / "p.json"
    assert main(["generate", "--tasks", "45", "--ground", "15", "--uavs", "4", "--ugvs", "2", "--seed", "3",
                 "-o", str(inst)]) == 0
    assert main(["plan", str(inst), "--method", "lower-bound", "-o", str(plan)]) == 0
    bound = json.loads(plan.read_text())["planner"]["lower_bound_s"]
    lines = capsys.readouterr().out.splitlines()
    said = [x for x in lines if "no plan ends before" in x]
    assert said and f"{bound / 60:.2f} min" in said[0] and "path cover" in said[0]
