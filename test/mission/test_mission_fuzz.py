"""Fuzz the task and team topics against the mission model: no crash, every refusal named (field
and reason), a refused message leaves the accepted state as it was, and what was accepted can
always be folded into a feasible plan."""
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coroute_ros.mission.model import MissionModel
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate

BASE = generate(10, 5, 2, 1, seed=4)

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(0, 20000), st.integers(-5, 30000),
                    st.just("7"), st.none(), st.booleans())
ids = st.one_of(st.sampled_from(["a0", "a1", "g0", "g1", "n0", "n1", "n2", "", " x", "ü", "a" * 70]),
                st.text(max_size=4))
names = st.one_of(st.sampled_from(["uav0", "uav1", "uav2", "ugv0", "ugv1", "ugv2", "9x", "a b", ""]),
                  st.text(max_size=3))


@st.composite
def task(draw):
    d = {}
    if draw(st.integers(0, 9)) > 0:  # now and then a task with no id at all
        d["id"] = draw(ids)
    d["kind"] = draw(st.sampled_from(["aerial", "ground", "ground", "drone", None]))
    if draw(st.booleans()):
        d["x"], d["y"] = draw(numbers), draw(numbers)
    if draw(st.booleans()):
        d["road_node"] = draw(st.one_of(st.integers(-2, 30), numbers))
    if draw(st.integers(0, 9)) == 0:
        d["colour"] = "red"
    if d["kind"] == "aerial" and draw(st.booleans()):  # many plausible aerial points near the roads
        d["x"], d["y"] = draw(st.floats(0, 16000)), draw(st.floats(2000, 16000))
    return d


@st.composite
def plausible(draw):
    """Messages that are mostly valid, so accepted state builds up."""
    if draw(st.booleans()):
        tid = draw(st.sampled_from(["n0", "n1", "n2", "n3", "a0", "g1"]))
        if draw(st.booleans()):
            t = {"id": tid, "kind": "aerial", "x": draw(st.floats(1000, 15000)), "y": draw(st.floats(3000, 14000))}
        else:
            t = {"id": tid, "kind": "ground", "road_node": draw(st.integers(0, 27))}
        if draw(st.integers(0, 3)) == 0:
            return "tasks", json.dumps({"op": "remove", "ids": [tid]})
        return "tasks", json.dumps({"op": "add", "tasks": [t]})
    op = draw(st.sampled_from(["set", "add", "remove"]))
    return "team", json.dumps({"op": op, "uavs": draw(st.lists(st.sampled_from(["uav0", "uav1", "uav2", "uav3"]),
                                                               max_size=2, unique=True)),
                               "ugvs": draw(st.lists(st.sampled_from(["ugv0", "ugv1", "ugv2"]), max_size=2,
                                                     unique=True))})


@st.composite
def message(draw):
    choice = draw(st.integers(0, 9))
    if choice >= 6:
        return draw(plausible())
    if choice == 0:
        return "tasks", json.dumps({"op": "add", "tasks": draw(st.lists(task(), max_size=3))})
    if choice == 1:
        return "tasks", json.dumps({"op": "remove", "ids": draw(st.lists(ids, max_size=3))})
    if choice == 2:
        return "tasks", json.dumps(draw(task()))
    if choice == 3:
        op = draw(st.sampled_from(["set", "add", "remove", "swap"]))
        return "team", json.dumps({"op": op, "uavs": draw(st.lists(names, max_size=3)),
                                   "ugvs": draw(st.lists(names, max_size=2))})
    if choice == 4:
        return draw(st.sampled_from(["tasks", "team"])), draw(st.text(max_size=20))
    return "tasks", draw(st.sampled_from(['{"op": "add", "tasks": [{"id": "z", "kind": "aerial", "x": NaN, "y": 1}]}',
                                          '{"op": "add", "tasks": [{"id": "z", "kind": "aerial", "x": -Infinity, "y": '
                                          '1}]}',
                                          '[]', 'null', '{"op": "add", "tasks": {}}']))


def fresh():
    m = MissionModel(BASE)
    job = m.initial_job()
    m.accept(job, plan_greedy_construct(job.instance), 0.0, "greedy-construct")
    return m


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(message(), min_size=1, max_size=8))
def test_fuzz_messages(msgs):
    m = fresh()
    for topic, text in msgs:
        before = json.dumps(m.to_dict(), sort_keys=True)
        try:
            out = (m.submit_tasks if topic == "tasks" else m.submit_team)(text)
        except InputError as e:
            assert isinstance(e.field, str) and e.field and isinstance(e.reason, str) and e.reason
            assert m.last_refusal["field"] == e.field and m.last_refusal["reason"] == e.reason
            assert json.dumps(m.to_dict(), sort_keys=True) == before
        else:
            assert set(out) == {"queued", "unchanged"}
            if out["queued"] == 0:
                assert json.dumps(m.to_dict(), sort_keys=True) == before
    if m.has_pending():  # whatever was accepted folds into a feasible plan mid-mission
        job = m.prepare(0.3 * m.current.mission_time_s)
        rev = m.accept(job, plan_greedy_construct(job.instance), 0.0, "greedy-construct")
        assert not m.pending
        assert {t.id for t in rev.instance.tasks} == {t.id for t in m.tasks}
