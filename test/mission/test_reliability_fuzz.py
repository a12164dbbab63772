"""Hostile documents: random and malformed coroute.instance/1 and coroute.plan/1 JSON thrown at
Instance.from_dict, Plan.from_dict, simulate() and `coroute check` (in-process, plus two real
subprocess runs). Never a crash or a traceback: a refusal is an InputError naming its field, and the
command line prints one line and exits 2 (unreadable) or 1 (infeasible)."""
import contextlib
import copy
import io
import json
import math
import subprocess
import sys
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coroute_ros.cli.main import main as cli_main
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import Instance
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate

ROOT = Path(__file__).resolve().parents[2]
BASE = generate(6, 4, 2, 1, seed=5)
BASE_DOC = BASE.to_dict()
PLAN_DOC = plan_greedy_construct(BASE).to_dict()

junk = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-3, 40), st.floats(allow_nan=True),
                              st.text(max_size=5), st.sampled_from(["g0", "a0", "uav0", "ugv0", "coroute.plan/1"])),
                    lambda c: st.one_of(st.lists(c, max_size=3), st.dictionaries(st.text(max_size=6), c, max_size=3)),
                    max_leaves=8)


def _paths(doc, prefix=()):
    """Every (path) to a value inside a JSON document."""
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw, base):
    """`base` with a few values replaced, deleted or duplicated: mostly-valid documents reach deep checks."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(doc) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        what = draw(st.integers(0, 5))
        old = parent[path[-1]]
        if what >= 4 and isinstance(old, (int, float)) and not isinstance(old, bool):  # plausible, often valid
            parent[path[-1]] = draw(st.sampled_from([old * 0.5, old * 1.5, old + 1, -old, 0, 1e12]))
        elif what >= 4 and isinstance(old, str):
            parent[path[-1]] = draw(st.sampled_from(["g0", "a1", "uav1", "ugv0", old + "x", "visit"]))
        elif what == 0 and isinstance(parent, dict):
            del parent[path[-1]]
        elif what == 1 and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[path[-1]]))
        else:
            parent[path[-1]] = draw(junk)
    return doc


documents = st.one_of(junk, mutated(BASE_DOC), mutated(BASE_DOC), st.just(BASE_DOC))
plans = st.one_of(junk, mutated(PLAN_DOC), mutated(PLAN_DOC), mutated(PLAN_DOC))


def _check_refusal(e: InputError):
    assert isinstance(e.field, str) and e.field and isinstance(e.reason, str) and e.reason


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents, plans)
def test_fuzz_documents_against_the_core(doc, pdoc):
    try:
        inst = Instance.from_dict(doc)
    except InputError as e:
        _check_refusal(e)
        inst = BASE
    try:
        plan = Plan.from_dict(pdoc)
    except InputError as e:
        _check_refusal(e)
        return
    res = simulate(inst, plan)  # a readable plan is judged, never raises
    assert res.feasible in (True, False)
    if res.feasible:
        assert math.isfinite(res.mission_time_s)
    else:
        assert res.violations and all(str(v) for v in res.violations)


def _run_check(tmp, inst_text, plan_text):
    ip, pp = Path(tmp) / "i.json", Path(tmp) / "p.json"
    ip.write_text(inst_text)
    pp.write_text(plan_text)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli_main(["check", str(ip), str(pp)])
    return code, out.getvalue(), err.getvalue()


def _text(doc, draw_raw):
    if draw_raw is not None:
        return draw_raw
    try:
        return json.dumps(doc, allow_nan=True)
    except (TypeError, ValueError):
        return "{"


raw = st.one_of(st.none(), st.none(), st.text(max_size=30),
                st.sampled_from(["", "{", "[]", "null", "NaN", '{"schema": "coroute.instance/1"}', "\x00\xff",
                                 '{"schema": "coroute.plan/1", "uavs": {"uav0": [{"visit": "a0"}]}}']))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                               HealthCheck.function_scoped_fixture])
@given(documents, plans, raw, raw)
def test_fuzz_coroute_check_in_process(tmp_path, doc, pdoc, raw_i, raw_p):
    code, out, err = _run_check(tmp_path, _text(doc, raw_i), _text(pdoc, raw_p))
    assert "Traceback" not in out + err
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("coroute check: error: "), err
        assert out == ""
    else:
        assert code in (0, 1), (code, out, err)
        assert err == ""
        assert out.strip().splitlines()[-1].startswith(("feasible", "infeasible"))


def test_coroute_check_subprocess_refuses_in_one_line(tmp_path):
    bad = copy.deepcopy(BASE_DOC)
    next(t for t in bad["tasks"] if t["kind"] == "aerial")["x"] = "far"
    cases = [("{not json", json.dumps(PLAN_DOC), 2),
             (json.dumps(bad), json.dumps(PLAN_DOC), 2),
             (json.dumps(BASE_DOC), json.dumps({**PLAN_DOC, "uavs": {"uav0": [{"visit": "a0"}]}, "ugvs": {}}), 1)]
    for i, (it, pt, want) in enumerate(cases[:2]):
        ip, pp = tmp_path / f"i{i}.json", tmp_path / f"p{i}.json"
        ip.write_text(it)
        pp.write_text(pt)
        r = subprocess.run([sys.executable, "-m", "coroute_ros.cli.main", "check", str(ip), str(pp)], cwd=ROOT,
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == want, r.stdout + r.stderr
        assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    code, out, err = _run_check(tmp_path, *cases[2][:2])
    assert code == 1 and "violation" in out and err == ""
