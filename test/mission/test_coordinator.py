"""The mission coordinator without ROS: events, fleet state and ticks in, outboxes out, wall time
from a clock the test turns (mission/coordinator.py)."""
import json
import math
import subprocess
import sys

import pytest

from coroute_ros.mission import coordinator as coordinator_module
from coroute_ros.mission.coordinator import MissionCoordinator, PlannerSettings
from coroute_ros.mission.simulated_fleet import Fleet
from coroute_ros.mission.measured import UNMEASURED_RESERVE
from coroute_ros.mission.link import EventOutbox
from coroute_ros.mission.model import MissionModel
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.plan import Plan

NEW_TASK = json.dumps({"op": "add", "tasks": [{"id": "n0", "kind": "aerial", "x": 7200.0, "y": 9400.0}]})


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def planned(persist=None, **settings):
    """A coordinator of a U15G5 2-1 mission with its first revision made (greedy-construct)."""
    clock = Clock()
    c = MissionCoordinator(MissionModel(generate(15, 5, 2, 1, seed=1)),
                           PlannerSettings(**{"method": "greedy-construct", **settings}), clock=clock,
                           persist=persist)
    (job,) = c.start().jobs
    out = c.run_job(job)
    assert [p.revision.number for p in out.plans] == [1] and not c.planning
    return c, clock


def first_recharge(c, uav="uav0"):
    cur = c.model.current
    k = next(i for i, s in enumerate(cur.plan.uavs[uav]) if s.action == "recharge")
    return cur.plan.uavs[uav][k], cur.timelines[uav][k]


def recharge_event(c, seq, uav="uav0"):
    step, t = first_recharge(c, uav)
    return {"run": "f1", "seq": seq, "type": "recharge_start", "t": t.start_s, "agent": uav, "ugv": step.partner,
            "point": t.point, "end_s": t.end_s}


def test_the_coordinator_imports_no_ros():
    code = "import sys, coroute_ros.mission.coordinator; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_recharge_event_with_changes_queued_holds_at_its_end_and_replans():
    c, _ = planned()
    submitted = c.submit_tasks(NEW_TASK)
    assert submitted.results[0]["status"] == "queued" and c.model.has_pending()
    ev = recharge_event(c, 1)
    out = c.on_event(ev)
    (job,) = out.jobs
    assert job.kind == "replan" and job.horizon_s == pytest.approx(ev["end_s"])
    assert c.planning
    (sync,) = out.syncs
    assert sync["answer"] == {"event": 1, "hold_s": ev["end_s"], "revision": 2}
    assert sync["hold"]["t"] == pytest.approx(ev["end_s"]) and sync["hold"]["revision"] == 2
    assert sync["revision"] == 1 and sync["acked"] == 1 and sync["run"] == "f1"
    assert ev["point"] in c.model.reported_visited

    done = c.run_job(job)
    (release,) = done.plans
    assert release.revision.number == 2 and release.revision.effective_s == pytest.approx(ev["end_s"])
    assert any(t["id"] == "n0" for t in release.message()["instance"]["tasks"])
    assert done.syncs[-1]["revision"] == 2 and done.syncs[-1]["seq"] > sync["seq"]
    assert [r["status"] for r in done.results] == ["folded"]
    assert done.results[0]["request_id"] == submitted.results[0]["request_id"]
    assert not c.planning and not c.model.has_pending() and c.status()["revision"] == 2


def test_recharge_event_with_nothing_queued_carries_on():
    c, _ = planned()
    out = c.on_event(recharge_event(c, 1))
    assert not out.jobs and not c.planning
    assert out.syncs[-1]["answer"] == {"event": 1, "hold_s": None, "revision": None}
    assert out.syncs[-1]["hold"] is None


def test_a_repeated_event_is_ignored_and_stays_acknowledged():
    c, _ = planned()
    c.submit_tasks(NEW_TASK)
    ev = recharge_event(c, 1)
    first = c.on_event(ev)
    assert first.jobs
    acks = c.flush_acks()
    assert acks.syncs[-1]["acked"] == 1
    again = c.on_event(dict(ev))  # the fleet sends it again (it had not heard the ack yet)
    assert not again.jobs and not again.syncs and not again.logs
    assert not c.flush_acks().syncs  # nothing new to acknowledge: the latched sync already says acked 1
    assert c.inbox.acked == 1 and c.answer["event"] == 1
    # the next event in order is processed
    nxt = c.on_event({"run": "f1", "seq": 2, "type": "visit", "t": ev["t"] + 1.0, "agent": "uav1", "point": "x",
                      "step": 0})
    assert not nxt.logs and c.flush_acks().syncs[-1]["acked"] == 2


def test_steps_done_count_a_recharge_once_it_starts_not_when_the_uav_lands():
    c, _ = planned()
    ev = recharge_event(c, 2)
    uav_k = next(i for i, s in enumerate(c.model.current.plan.uavs["uav0"]) if s.action == "recharge")
    c.on_event({"run": "f1", "seq": 1, "type": "landed", "t": ev["t"], "agent": "uav0", "point": ev["point"],
                "ugv": ev["ugv"], "step": uav_k})
    assert c.model.progress["uav0"] == uav_k  # landed: the recharge may never start (its UGV may be lost)
    c.on_event({**ev, "step": uav_k, "ugv_step": 0})
    assert c.model.progress["uav0"] == uav_k + 1 and c.model.progress[ev["ugv"]] == 1


def test_a_gap_in_the_event_numbers_waits_for_the_missing_event():
    c, _ = planned()
    out = c.on_event({"run": "f1", "seq": 2, "type": "visit", "t": 10.0, "agent": "uav0", "point": "p"})
    assert c.inbox.acked == 0 and "p" not in c.model.reported_visited and not out.logs


def fleet_state(t, agents, revision=1, **extra):
    return {"t": t, "revision": revision, "agents": {a: {"kind": a[:3], "x": 0.0, "y": 0.0, "mode": "idle",
                                                         "step": 0, "steps": 3} for a in agents}, **extra}


def test_a_silent_agent_is_lost_after_lost_timeout_and_replanned_around():
    c, clock = planned(lost_timeout=2.0)
    everyone, rest = ["uav0", "uav1", "ugv0"], ["uav0", "ugv0"]
    for i in range(10):  # 1 wall s of everyone, the fleet at 240 mission s per wall s
        clock.now = 0.1 * i
        c.on_fleet_state(fleet_state(240.0 * clock.now, everyone))
    assert c.fleet_speed() == pytest.approx(240.0)
    for i in range(10, 29):  # uav1 silent from here on
        clock.now = 0.1 * i
        c.on_fleet_state(fleet_state(240.0 * clock.now, rest))
        assert not c.tick().jobs and not c.model.lost  # under 2 s of silence
    assert c.agent_states["uav1"]["t"] == pytest.approx(240.0 * 0.9)
    clock.now = 3.0
    c.on_fleet_state(json.dumps(fleet_state(720.0, rest)))  # the JSON text, as on the topic
    out = c.tick()
    assert c.model.lost == {"uav1"} and "uav1" not in c.model.projected_team()[0]
    (job,) = out.jobs
    # ahead of the fleet by the replan's budget (2 s of the fleet's 240 mission s a wall s): it need not wait
    assert job.horizon_s == pytest.approx(720.0 + 2.0 * 240.0) and job.reason == "uav1 lost"
    assert out.syncs[-1]["hold"]["revision"] == 2 and any("uav1 silent for 2.1 s" in t for _, t in out.logs)
    done = c.run_job(job)
    assert done.plans and "uav1" in done.plans[0].revision.instance.team.failed
    assert c.model.team.uavs == ("uav0",)


def test_nobody_is_lost_while_the_whole_fleet_link_is_silent():
    c, clock = planned(lost_timeout=2.0)
    everyone = ["uav0", "uav1", "ugv0"]
    for i in range(10):
        clock.now = 0.1 * i
        c.on_fleet_state(fleet_state(240.0 * clock.now, everyone))
    clock.now = 30.0  # no fleet state for 29 s: the fleet (or the link) is down, not its agents
    out = c.tick()
    assert not c.model.lost and not out.jobs
    for i in range(27):  # back, but without uav1: its silence counts from the link's return
        clock.now = 30.0 + 0.1 * i
        c.on_fleet_state(fleet_state(300.0 + 24.0 * i, ["uav0", "ugv0"]))
        c.tick()
        assert ("uav1" in c.model.lost) == (clock.now - 30.0 > 2.0)


def play(c, fleet, link, until_routes_done=True):
    """Run the simulated fleet to its end, every event through the coordinator (nothing is queued)."""
    outs = []
    while True:
        evs = fleet.advance(math.inf)
        for e in evs:
            outs.append(c.on_event(link.add(e.to_dict())))
            assert not outs[-1].jobs
        for sync in c.flush_acks().syncs:
            link.ack(sync["run"], sync["acked"])
        if not evs or evs[-1].type == "routes_done":
            return outs


def test_routes_done_with_every_task_visited_gives_the_verdict_complete():
    # planned for the world the fleet flies (no margin, a floor at the reserve a world not yet measured
    # keeps, so its legs measure nothing that changes the plan): nothing to replan for
    c, _ = planned(energy_margin=0.0, battery_reserve=UNMEASURED_RESERVE)
    cur = c.model.current
    fleet = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    outs = play(c, fleet, EventOutbox())
    assert c.model.counts()["remaining"] == 0 and not c.model.has_pending()
    assert c.verdict == {"complete": True, "reason": None} and c.complete
    assert outs[-1].syncs[-1]["verdict"] == {"complete": True, "reason": None}
    assert c.status()["mission_complete"] is True


def test_routes_done_with_a_task_not_reported_waits_without_a_verdict():
    c, _ = planned(energy_margin=0.0, battery_reserve=UNMEASURED_RESERVE)
    cur = c.model.current
    fleet = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    link = EventOutbox()
    missing = next(s.point for s in cur.plan.uavs["uav0"]
                   if s.action == "visit" and not cur.instance.task(s.point).is_ground)
    while True:
        evs = fleet.advance(math.inf)
        for e in evs:
            if not (e.type == "visit" and e.data.get("point") == missing):
                last = c.on_event(link.add(e.to_dict()))
        if not evs or evs[-1].type == "routes_done":
            break
    assert c.verdict is None and not c.complete
    assert any("1 task(s) are not reported visited" in t for level, t in last.logs if level == "warning")


def test_a_refused_plan_falls_back_to_greedy_construct():
    c, _ = planned()
    c.submit_tasks(NEW_TASK)
    (job,) = c.on_event(recharge_event(c, 1)).jobs

    def infeasible(inst, time_limit):
        return Plan(inst.name, {}, {}), "drl"

    out = c.run_job(job, infeasible)
    (release,) = out.plans
    assert release.revision.number == 2 and release.revision.method == "greedy-construct"
    assert c.fallback_reason.startswith("drl plan refused: ") and "infeasible" in c.fallback_reason
    assert any(level == "warning" and "drl plan refused" in t and "trying greedy-construct" in t
               for level, t in out.logs)
    assert c.health(c.status())[0] == 1  # a fallback is a warning


def test_a_refused_fallback_releases_the_fleet_and_keeps_the_changes(monkeypatch):
    c, _ = planned()
    c.submit_tasks(NEW_TASK)
    (job,) = c.on_event(recharge_event(c, 1)).jobs
    monkeypatch.setattr(coordinator_module, "fallback_plan", lambda inst: Plan(inst.name, {}, {}))
    out = c.run_job(job, lambda inst, time_limit: (Plan(inst.name, {}, {}), "drl"))
    assert not out.plans and out.syncs[-1]["hold"] is None and out.syncs[-1]["revision"] == 1
    assert c.model.has_pending() and c.model.last_refusal["topic"] == "replan"
    assert c.model.last_refusal["field"] == "revision 2" and not c.planning


def test_a_replan_is_dropped_when_the_fleet_went_past_the_horizon():
    c, _ = planned()
    c.hold_wait_s = 0.0
    c.submit_tasks(NEW_TASK)
    ev = recharge_event(c, 1)
    (job,) = c.on_event(ev).jobs
    c.on_fleet_state(fleet_state(ev["end_s"] + 300.0, [], hold=None))
    out = c.run_job(job)
    assert not out.plans and out.syncs[-1]["hold"] is None and c.model.has_pending()
    assert any("did not hold" in t for _, t in out.logs)
    # the fleet holding for revision 2 at the horizon: the same change becomes revision 2
    (job,) = c.on_event({**recharge_event(c, 2), "t": ev["t"] + 1.0}).jobs
    c.on_fleet_state(fleet_state(ev["t"] + 1.0, [], hold={"t": job.horizon_s, "revision": 2}))
    assert [p.revision.number for p in c.run_job(job).plans] == [2]


def test_a_resumed_mission_releases_a_hold_that_died_with_the_old_process():
    saved = []
    c, _ = planned(persist=saved.append)
    c.submit_tasks(NEW_TASK)
    (job,) = c.on_event(recharge_event(c, 1)).jobs
    state = saved[-1]
    assert state["link"]["hold"]["revision"] == 2 and state["link"]["inbox"]["acked"] == 1
    again = MissionCoordinator.from_dict(json.loads(json.dumps(state)), PlannerSettings(method="greedy-construct"))
    out = again.start()
    assert not out.jobs and [p.revision.number for p in out.plans] == [1]
    assert again.hold is None and out.syncs[-1]["hold"] is None and out.syncs[-1]["acked"] == 1
    assert out.syncs[-1]["seq"] > state["link"]["sync_seq"] and again.model.has_pending()
    assert any(level == "warning" and "died with the old process" in t for level, t in out.logs)


def test_a_finished_replan_waits_for_the_fleet_state_to_show_the_hold():
    """The fleet state still before the horizon, not holding yet: the replan waits (a counted number
    of polls, so the frozen test clock ends it) and is dropped if the fleet goes past meanwhile."""
    c, _ = planned()
    c.submit_tasks(NEW_TASK)
    ev = recharge_event(c, 1)
    (job,) = c.on_event(ev).jobs
    c.on_fleet_state(fleet_state(ev["t"], [], hold=None))
    polls = []

    def sleep(s):
        polls.append(s)
        if len(polls) == 3:  # the fleet could not hold: it is past the horizon
            c.on_fleet_state(fleet_state(ev["end_s"] + 10.0, [], hold=None))

    c.sleep = sleep
    out = c.run_job(job)
    assert len(polls) == 3 and not out.plans and c.model.has_pending()
    # no word from the fleet within hold_wait_s: the revision takes effect at the horizon
    (job,) = c.on_event({**recharge_event(c, 2), "t": ev["t"] + 1.0}).jobs
    c.on_fleet_state(fleet_state(ev["t"] + 1.0, [], hold=None))
    polls.clear()
    c.sleep = polls.append
    assert [p.revision.number for p in c.run_job(job).plans] == [2]
    assert len(polls) == round(c.hold_wait_s / coordinator_module.HOLD_POLL_S)


def unheard_revision_2(persist=None):
    """Revision 2 planned for a recharge event (a task added) while the fleet showed its hold, and
    not yet heard of by the fleet: (coordinator, its recharge event)."""
    c, clock = planned(persist=persist)
    c.submit_tasks(json.dumps({**json.loads(NEW_TASK), "request_id": "late-task"}))
    ev = recharge_event(c, 1)
    (job,) = c.on_event(ev).jobs
    c.on_fleet_state(fleet_state(ev["t"], [], hold={"t": job.horizon_s, "revision": 2}))
    assert [p.revision.number for p in c.run_job(job).plans] == [2]
    return c, ev


def where_revision_2_starts(c):
    """Every agent of the fleet state idle at the first step revision 2 plans anew: what it keeps."""
    cur = c.model.current
    return {a: {"kind": a[:3], "x": 0.0, "y": 0.0, "mode": "idle", "step": k, "steps": 9}
            for a, k in cur.committed.items()}


def test_a_revision_the_fleet_can_still_take_late_is_kept_and_no_replan_builds_on_it_meanwhile():
    c, ev = unheard_revision_2()
    late = {"t": ev["end_s"] + 5.0, "revision": 1, "agents": where_revision_2_starts(c), "hold": None}
    out = c.on_fleet_state(late)  # past the horizon on revision 1, but nothing flown that revision 2 changes
    assert c.model.current.number == 2 and not out.logs and [s.revision.number for s in c.model.superseded] == [1]
    c.submit_tasks(json.dumps({"op": "add", "tasks": [{"id": "n1", "kind": "aerial", "x": 7300.0, "y": 9300.0}]}))
    answered = c.on_event({**recharge_event(c, 2, "uav1"), "t": ev["end_s"] + 6.0, "end_s": ev["end_s"] + 600.0,
                           "revision": 1})
    assert not answered.jobs and answered.syncs[-1]["answer"]["hold_s"] is None  # revision 2 may never be flown
    c.on_fleet_state({**late, "revision": 2})  # it is: nothing to go back to, the change waits for the next event
    assert not c.model.superseded and c.model.has_pending()
    (job,) = c.on_event({**recharge_event(c, 3, "uav1"), "t": ev["end_s"] + 7.0, "end_s": ev["end_s"] + 700.0,
                         "revision": 2}).jobs
    assert c.hold["revision"] == 3


def test_a_restarted_planner_still_drops_the_revision_the_fleet_refused():
    """The refusal comes after a restart: the state file kept the revision before (and what the refused
    one folded in), so the planner goes back to it and numbers the next revision after the refused one."""
    saved = []
    c, ev = unheard_revision_2(persist=saved.append)
    state = json.loads(json.dumps(saved[-1]))
    assert state["last_number"] == 2 and [s["revision"]["number"] for s in state["superseded"]] == [1]
    again = MissionCoordinator.from_dict(state, PlannerSettings(method="greedy-construct"))
    assert again.model.to_dict() == MissionModel.from_dict(json.loads(json.dumps(again.model.to_dict()))).to_dict()
    again.start()
    refusal = {"run": "f1", "seq": 2, "type": "violation", "t": ev["end_s"] + 300.0, "agent": "uav0",
               "rule": "plan_rewrites_history", "message": "revision 2 changes steps uav0 has done; revision refused",
               "refused": 2, "revision": 1}
    out = again.on_event(refusal)
    m = again.model
    assert m.current.number == 1 and out.syncs[-1]["revision"] == 1 and out.syncs[-1]["hold"] is None
    assert [c.msg.request_id for c in m.pending] == ["late-task"] and "n0" not in {t.id for t in m.tasks}
    assert any(level == "warning" and "dropped revision(s) 2" in t for level, t in out.logs)
    assert any("revision(s) 2 dropped" in n for n in again.status()["notes"])
    back = MissionModel.from_dict(json.loads(json.dumps(m.to_dict())))
    assert back.next_number() == 3 and not back.superseded and [c.msg.request_id for c in back.pending] == ["late-task"]
    (job,) = again.on_event({**recharge_event(again, 3, "uav1"), "revision": 1, "t": ev["end_s"] + 310.0,
                             "end_s": ev["end_s"] + 900.0}).jobs
    done = again.run_job(job)
    assert [p.revision.number for p in done.plans] == [3]
    assert [(r["request_id"], r["revision"]) for r in done.results] == [("late-task", 3)]
