"""The mission model and the simulated fleet, without ROS: messages, replanning from committed
prefixes, team changes, executing and checking the whole mission."""
import json
import math

import pytest

from coroute_ros.mission.simulated_fleet import Fleet
from coroute_ros.mission.messages import MessageError, parse_task_message, parse_team_message
from coroute_ros.mission.model import MissionModel
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.errors import InputError
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import Plan, recharge, visit
from coroute_ros.simulation.simulator import simulate


def new_model(aerial=15, ground=5, uavs=2, ugvs=1, seed=1):
    m = MissionModel(generate(aerial, ground, uavs, ugvs, seed=seed))
    job = m.initial_job()
    m.accept(job, plan_greedy_construct(job.instance), 0.0, "greedy-construct")
    return m


def snapshot(m):
    d = m.to_dict()
    return json.dumps({k: v for k, v in d.items()}, sort_keys=True)


def play(m, script=(), until=math.inf, silent=(), lost_at=None, late=False):
    """Run the fleet to the end; `script`: [(sim time, "tasks"|"team", text)] submitted at the first
    recharge event at or after that time, folded in there as the planner node does."""
    cur = m.current
    f = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    script = list(script)
    replans = []
    while True:
        evs = f.advance(until)
        for e in evs:
            if e.type in ("visit", "recharge_start") and e.agent not in silent:
                m.report_visit(e.data["point"])
        for name, a in f.agents.items():  # what the node reads from /coroute/fleet/state
            if name not in silent:
                m.report_progress(name, a.k + (1 if a.mode == "recharging" else 0))
        if lost_at is not None and f.t >= lost_at:
            for a in silent:
                m.mark_lost(a, "silent")
            lost_at = None
        acks = [e for e in evs if e.needs_ack]
        if not acks:
            break
        e = acks[-1]
        while script and f.t >= script[0][0]:
            _, kind, text = script.pop(0)
            (m.submit_tasks if kind == "tasks" else m.submit_team)(text)
        if m.has_pending():
            horizon = e.data["end_s"] if e.type == "recharge_start" else e.t
            job = m.prepare(horizon)
            rev = m.accept(job, plan_greedy_construct(job.instance), 0.0, "greedy-construct")
            if late:  # the plan arrives only once the fleet holds at the horizon, as with a slow planner
                while f.t < horizon:
                    f.advance(horizon, before=True)
            assert not f.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number)
            replans.append(rev)
            continue
        if e.type == "routes_done":
            break
    return f, replans


# ---- messages --------------------------------------------------------------------------------
BAD_TASK_MESSAGES = [
    ('{"op": "add", "tasks": [{"id": "n1", "kind": "aerial", "x": NaN, "y": 1}]}', "tasks[0].x"),
    ('{"op": "add", "tasks": [{"id": "n1", "kind": "aerial", "x": 1, "y": Infinity}]}', "tasks[0].y"),
    ('{"op": "add", "tasks": [{"id": "n1", "kind": "hover", "x": 1, "y": 1}]}', "tasks[0].kind"),
    ('{"op": "add", "tasks": [{"id": "n1", "kind": "aerial", "x": 1}]}', "tasks[0].y"),
    ('{"op": "add", "tasks": [{"id": "n1", "kind": "aerial", "x": "1", "y": 1}]}', "tasks[0].x"),
    ('{"op": "add", "tasks": []}', "tasks"),
    ('{"op": "move"}', "op"),
    ('{"op": "add", "tasks": [', "message"),
    ('[1, 2]', "message"),
]
BAD_TEAM_MESSAGES = [
    ('{"op": "set", "uavs": [], "ugvs": ["ugv0"]}', "uavs"),
    ('{"op": "set", "uavs": ["uav0"], "ugvs": []}', "ugvs"),
    ('{"op": "set", "uavs": ["uav 0"], "ugvs": ["ugv0"]}', "uavs[0]"),
    ('{"op": "set", "uavs": ["a"], "ugvs": ["a"]}', "ugvs[0]"),
    ('{"op": "add"}', "message"),
    ('{"op": "set", "uavs": "uav0"}', "uavs"),
    ('not json', "message"),
]


@pytest.mark.parametrize("parse, text, field", [(parse_task_message, *case) for case in BAD_TASK_MESSAGES]
                         + [(parse_team_message, *case) for case in BAD_TEAM_MESSAGES])
def test_bad_messages_are_named(parse, text, field):
    with pytest.raises(MessageError) as e:
        parse(text)
    assert e.value.field == field


def test_model_refusals_change_nothing():
    m = new_model()
    before = snapshot(m)
    far = {"id": "far", "kind": "aerial", "x": 90000.0, "y": 90000.0}
    existing = next(t for t in m.tasks if t.kind == "aerial")
    bad = [
        ("tasks", json.dumps({"op": "add", "tasks": [far]}), "out of every UAV's reach"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "gx", "kind": "ground", "road_node": 99}]}),
         "off the road"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": "gy", "kind": "ground", "x": 1.0, "y": 2.0}]}),
         "off the road"),
        ("tasks", json.dumps({"op": "add", "tasks": [{"id": existing.id, "kind": "aerial", "x": existing.x + 50,
                                                      "y": existing.y}]}), "other coordinates"),
        ("tasks", json.dumps({"op": "remove", "ids": [m.base.depot]}), "depot"),
        ("tasks", json.dumps({"op": "remove", "ids": ["nope"]}), "no task"),
        ("team", json.dumps({"op": "remove", "uavs": ["uav0", "uav1"]}), "no UAV"),
        ("team", json.dumps({"op": "remove", "ugvs": ["ugv0"]}), "no UGV"),
        ("team", json.dumps({"op": "remove", "uavs": ["uav9"]}), "not in the team"),
        ("team", json.dumps({"op": "add", "uavs": ["ugv0"]}), "is a UGV"),
        ("team", '{"op": "set", "uavs": [], "ugvs": ["ugv0"]}', "no UAV"),
        ("tasks", "{malformed", "malformed JSON"),
    ]
    for topic, text, reason in bad:
        with pytest.raises(InputError) as e:
            (m.submit_tasks if topic == "tasks" else m.submit_team)(text)
        assert reason in str(e.value), (text, str(e.value))
        assert m.last_refusal["reason"] == e.value.reason
        assert snapshot(m) == before, text
    # a repeated id with the same coordinates changes nothing either
    same = {"id": existing.id, "kind": "aerial", "x": existing.x, "y": existing.y}
    assert m.submit_tasks(json.dumps({"op": "add", "tasks": [same]})) == {"queued": 0, "unchanged": 1}
    assert not m.has_pending()


def test_added_task_is_visited_and_whole_mission_checks():
    m = new_model()
    t1 = m.current.mission_time_s
    new = {"id": "n0", "kind": "aerial", "x": 7000.0, "y": 9500.0}
    f, replans = play(m, [(0.3 * t1, "tasks", json.dumps({"op": "add", "tasks": [new]}))], late=True)
    assert len(replans) == 1 and replans[0].new_tasks == ("n0",)
    assert replans[0].effective_s > 0.3 * t1
    ex = f.executed()
    assert "n0" in f.visited()
    res = simulate(f.instance, ex)
    assert res.feasible, res.violations
    assert abs(res.mission_time_s - ex.mission_time_s) < 0.1
    assert abs(ex.mission_time_s - m.current.mission_time_s) < 0.1
    assert not f.violations
    # what was committed before the horizon was not changed
    old, newp = m.history[0].plan, m.history[1].plan
    for a, k in replans[0].committed.items():
        steps = {**old.uavs, **old.ugvs}[a][:k]
        assert {**newp.uavs, **newp.ugvs}[a][:k] == steps


@pytest.mark.parametrize("late", [False, True])
def test_team_changes_remove_uav_add_ugv_and_uavs(late):
    m = new_model(aerial=20, ground=6, uavs=2, ugvs=1, seed=2)
    t1 = m.current.mission_time_s
    script = [(0.25 * t1, "team", json.dumps({"op": "remove", "uavs": ["uav1"]})),
              (0.45 * t1, "team", json.dumps({"op": "add", "uavs": ["uav2", "uav3"], "ugvs": ["ugv1"]}))]
    f, replans = play(m, script, late=late)
    assert len(replans) == 2
    ex = f.executed()
    res = simulate(f.instance, ex)
    assert res.feasible, res.violations
    assert abs(res.mission_time_s - ex.mission_time_s) < 0.1
    assert f.visited() >= {t.id for t in f.instance.tasks}
    # uav1 ends with a recharge, and flies nothing after the revision that removed it
    removal = replans[0]
    assert ex.uavs["uav1"][-1].action == "recharge"
    assert len(ex.uavs["uav1"]) == removal.committed["uav1"]
    assert ex.ugvs["ugv1"], "the added UGV is used"
    assert ex.uavs["uav2"] or ex.uavs["uav3"], "the added UAVs are used"
    assert m.team.uavs == ("uav0", "uav2", "uav3")
    # a removed name is not reused
    with pytest.raises(InputError, match="not reused"):
        m.submit_team(json.dumps({"op": "add", "uavs": ["uav1"]}))


def test_fleet_reports_broken_rules():
    inst = generate(15, 5, 1, 1, seed=1)
    far = sorted((t for t in inst.tasks if not t.is_ground), key=lambda t: -math.hypot(t.x, t.y))
    aerial = far[0].id
    ground = next(t.id for t in inst.tasks if t.is_ground and t.id != inst.depot)
    # one sortie over every aerial point: the battery cannot last; the UGV is told to stop at an aerial point
    steps = [visit(t.id) for t in inst.tasks if not t.is_ground] + [recharge(ground, "ugv0")]
    plan = Plan(inst.name, {"uav0": steps}, {"ugv0": [recharge(aerial, "uav0"), recharge(ground, "uav0")]})
    f = Fleet(inst, plan)
    f.advance(math.inf)
    rules = {v["rule"] for v in f.violations}
    assert "battery" in rules and "ugv_stop" in rules


def test_mission_model_round_trips():
    m = new_model()
    m.submit_tasks(json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial", "x": 7000.0, "y": 9000.0}]}))
    d = m.to_dict()
    m2 = MissionModel.from_dict(json.loads(json.dumps(d)))
    assert m2.to_dict() == d
    assert m2.current.number == m.current.number
    assert abs(m2.current.mission_time_s - m.current.mission_time_s) < 1e-6


def test_lost_uav_tasks_are_planned_again():
    m = new_model(aerial=20, ground=6, uavs=2, ugvs=1, seed=2)
    t1 = m.current.mission_time_s
    f, replans = play(m, silent=("uav1",), lost_at=0.3 * t1)
    assert len(replans) == 1 and "uav1" not in m.team.uavs and "uav1" in m.lost
    ex = f.executed()
    assert simulate(f.instance, ex).feasible
    by_uav1 = {s.point for s in ex.uavs["uav1"] if s.action == "visit"}
    by_others = {s.point for u, steps in ex.uavs.items() if u != "uav1" for s in steps if s.action == "visit"}
    # what uav1 did was never reported, so the others fly all of it again after it was lost
    aerial = {t.id for t in f.instance.tasks if not t.is_ground}
    assert aerial <= by_others
    assert by_uav1 & aerial and (by_uav1 & aerial) <= by_others
    assert any("marked lost" in n for n in m.notes)
    # the last UAV is never dropped
    assert not m.mark_lost("uav0", "silent")


def test_idle_agent_resumed_late_is_planned_realistically():
    """A task added near the end, when some agents are done: they leave at the horizon, the planner
    predicts exactly what the fleet then does, and the executed plan still checks (without a time
    claim, which coroute.plan/1 cannot state for an idle wait)."""
    m = new_model(aerial=30, ground=10, uavs=3, ugvs=2, seed=2)
    t1 = m.current.mission_time_s
    new = {"id": "n0", "kind": "aerial", "x": 7000.0, "y": 9500.0}
    f, replans = play(m, [(0.9 * t1, "tasks", json.dumps({"op": "add", "tasks": [new]}))], late=True)
    assert any("idle" in n for n in m.notes)
    ex = f.executed_for_check()
    assert ex.mission_time_s is None and "no wait step" in ex.planner["note"]
    res = simulate(f.instance, ex)
    assert res.feasible, res.violations
    assert "n0" in f.visited() and not f.violations
    assert abs(ex.planner["measured_mission_time_s"] - m.current.mission_time_s) < 0.1


def test_ugv_removed_and_task_removed_mid_mission():
    m = new_model(aerial=20, ground=6, uavs=2, ugvs=2, seed=3)
    t1 = m.current.mission_time_s
    cur = m.current
    # the aerial task planned last is surely not visited at 20 %
    last = max((t for a, tl in cur.timelines.items() if a.startswith("uav") for t in tl if t.action == "visit"),
               key=lambda t: t.arrive_s).point
    script = [(0.2 * t1, "tasks", json.dumps({"op": "remove", "ids": [last]})),
              (0.2 * t1, "team", json.dumps({"op": "remove", "ugvs": ["ugv1"]}))]
    f, replans = play(m, script, late=True)
    assert len(replans) == 1
    rev = replans[0]
    ex = f.executed_for_check()
    res = simulate(f.instance, ex)
    assert res.feasible, res.violations
    assert last not in {t.id for t in f.instance.tasks} and last not in f.visited()
    assert len(ex.ugvs["ugv1"]) == rev.committed["ugv1"]
    assert m.team.ugvs == ("ugv0",)
    assert f.visited() >= {t.id for t in f.instance.tasks}


def test_a_task_removed_and_added_again_before_the_replan_is_kept():
    m = new_model(aerial=20, ground=6, uavs=2, ugvs=2, seed=3)
    t1 = m.current.mission_time_s
    last = max((t for a, tl in m.current.timelines.items() if a.startswith("uav") for t in tl if t.action == "visit"),
               key=lambda t: t.arrive_s).point
    task = next(t for t in m.tasks if t.id == last)
    again = {"id": last, "kind": "aerial", "x": task.x, "y": task.y}
    script = [(0.2 * t1, "tasks", json.dumps({"op": "remove", "ids": [last]})),
              (0.2 * t1, "tasks", json.dumps({"op": "add", "tasks": [again]}))]
    f, replans = play(m, script, late=True)
    assert len(replans) == 1
    assert last in {t.id for t in f.instance.tasks} and last in f.visited()
    res = simulate(f.instance, f.executed_for_check())
    assert res.feasible, res.violations
