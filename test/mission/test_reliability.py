"""Reliability without ROS: a UGV that dies with UAVs bound for it (their recharges are released and
replanned on another UGV), a team that can no longer finish, and the fleet's record surviving a
restart from its state file."""
import functools
import json
import math

import pytest

from coroute_ros.bench.in_process import InProcessMission
from coroute_ros.mission.coordinator import MissionCoordinator, PlannerSettings
from coroute_ros.mission.simulated_fleet import WAITING, Fleet, fleet_from_dict, fleet_to_dict
from coroute_ros.mission.model import MissionModel
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.simulation.simulator import simulate


@functools.cache
def coordinator_of(m: MissionModel) -> MissionCoordinator:
    return MissionCoordinator(m)


def report(m, events):
    """Tell the model what the fleet reported, as the planner node's coordinator does."""
    for e in events:
        coordinator_of(m).report_event(e.to_dict())


def new_model(aerial=20, ground=6, uavs=2, ugvs=2, seed=3):
    m = MissionModel(generate(aerial, ground, uavs, ugvs, seed=seed))
    job = m.initial_job()
    m.accept(job, plan_greedy_construct(job.instance), 0.0, "greedy-construct")
    return m


def replan(m, f, horizon):
    job = m.prepare(horizon)
    rev = m.accept(job, plan_greedy_construct(job.instance), 0.0, "greedy-construct")
    while f.next_event_time() is not None and f.next_event_time() < horizon - 1e-3:
        report(m, f.advance(horizon, before=True))
    problems = f.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number)
    assert not problems, problems
    return rev


def run(m, f, kill=None, kill_at=None, lost_after=0.0, restart=False):
    """Play to the end. `kill` dies at sim time `kill_at`, is marked lost `lost_after` s later, and the
    planner replans right away at a horizon ahead of the fleet (as the node does on a lost agent)."""
    lost_at = None
    replans = []
    while True:
        evs = f.advance(math.inf if lost_at is None and kill_at is None else (kill_at or lost_at))
        report(m, evs)
        if restart and f.t > 0.4 * m.history[0].mission_time_s:  # the fleet process dies and comes back
            f = fleet_from_dict(json.loads(json.dumps(fleet_to_dict(f))))
            restart = False
        if kill_at is not None and f.t >= kill_at - 1e-9:
            f.kill(kill)
            kill_at, lost_at = None, f.t + lost_after
            continue
        if lost_at is not None and f.t >= lost_at - 1e-9:
            assert m.mark_lost(kill, "silent")
            lost_at = None
            replans.append(replan(m, f, f.t + 60.0))
            continue
        acks = [e for e in evs if e.needs_ack]
        if not acks:
            if f.next_event_time() is None and lost_at is None and kill_at is None:
                break
            continue
        e = acks[-1]
        if m.has_pending():
            replans.append(replan(m, f, e.data["end_s"] if e.type == "recharge_start" else e.t))
            continue
        if e.type == "routes_done":
            break
    return f, replans


def _bound_for(m, ugv, frac):
    """A time when some UAV has left for a recharge on `ugv` that has not started yet."""
    cur = m.current
    for u, steps in cur.plan.uavs.items():
        for s, t in zip(steps, cur.timelines[u]):
            if s.action == "recharge" and s.partner == ugv and t.depart_s > frac * cur.mission_time_s:
                return u, t.depart_s + 0.5 * (t.arrive_s - t.depart_s)
    return None, None


@pytest.mark.parametrize("seed, lost_after", [(3, 0.0), (3, 900.0), (5, 600.0)])
def test_dead_ugv_releases_the_uavs_bound_for_it(seed, lost_after):
    m = new_model(seed=seed)
    uav, t_kill = _bound_for(m, "ugv1", 0.2)
    assert uav is not None
    cur = m.current
    f = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    f, replans = run(m, f, kill="ugv1", kill_at=t_kill, lost_after=lost_after)
    assert replans and "ugv1" in m.lost and m.team.ugvs == ("ugv0",)
    assert not f.violations, f.violations  # no deadlock: nobody waits for ugv1 for ever
    assert f.agents[uav].mode != WAITING and f.done()
    assert any("lost UGV" in n for n in m.notes), m.notes
    # everything visited, the executed mission checks, ugv1 did no recharge after it died
    assert f.visited() >= {t.id for t in f.instance.tasks}
    ex = f.executed_for_check()
    res = simulate(f.instance, ex)
    assert res.feasible, res.violations
    assert all(r["end_s"] <= t_kill + 1e-6 or r["start_s"] < t_kill for r in f.agents["ugv1"].executed)
    assert all(s.partner != "ugv1" for s in m.current.plan.uavs[uav][replans[0].committed[uav]:])


def test_last_ugv_lost_is_an_error_and_the_plan_is_kept():
    m = new_model(aerial=10, ground=5, uavs=2, ugvs=1, seed=1)
    rev = m.current.number
    assert not m.mark_lost("ugv0", "silent for 5.0 s")
    assert m.error and "no UGV left" in m.error and "best partial plan" in m.error
    assert m.current.number == rev and not m.has_pending()
    m2 = MissionModel.from_dict(json.loads(json.dumps(m.to_dict())))
    assert m2.error == m.error and m2.lost == {"ugv0"}


def test_fleet_record_survives_a_restart():
    """The fleet's state, written out mid-mission and read back (as after SIGKILL), goes on to the
    same executed mission as a fleet that never stopped."""
    m = new_model(aerial=15, ground=5, uavs=2, ugvs=1, seed=1)
    cur = m.current
    ref = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    ref.advance(math.inf)
    while not ref.done():
        ref.advance(math.inf)
    f = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed)
    for frac in (0.1, 0.35, 0.6, 0.85):
        f.advance(frac * cur.mission_time_s)
        f = fleet_from_dict(json.loads(json.dumps(fleet_to_dict(f))))
    while not f.done():
        f.advance(math.inf)
    assert f.executed().to_dict() == ref.executed().to_dict()
    assert simulate(f.instance, f.executed()).feasible


TICK_S = 30.0  # mission seconds the fleet flies between two looks of the coordinator
SPEEDUP = 240.0  # mission seconds per second of the coordinator's clock (its fleet-speed estimate)
NEW_TASK = json.dumps({"op": "add", "request_id": "late-task",
                       "tasks": [{"id": "n0", "kind": "aerial", "x": 7200.0, "y": 9400.0}]})


def fly(mission, ticks=4000):
    """Fly on as the mock fleet and the planner node do: the fleet's events and state to the
    coordinator after every tick, each replan it asks for run and handed to the fleet at its
    horizon; until the verdict, or nothing moves any more."""
    coord, f = mission.coord, mission.fleet
    results, idle = [], 0
    for _ in range(ticks):
        evs = f.advance(f.t + TICK_S)
        out = mission.tell(evs)
        out.extend(mission.look())
        results += out.results
        for _job, done, _seconds, _problems in mission.run_jobs(out.jobs):
            results += done.results
        idle = idle + 1 if f.stalled() and not out.jobs and not evs else 0
        if (f.stalled() and coord.verdict is not None) or idle > 5:
            break
    return results


@pytest.mark.parametrize("refusal_heard", [True, False])
def test_a_revision_the_fleet_gave_up_holding_for_is_dropped_and_its_task_flown_from_where_the_fleet_is(
        refusal_heard):
    """The fleet holds at a recharge's end for revision 2 (a task was added); the link drops, the
    fleet's hold_timeout passes and it flies on with revision 1; revision 2 arrives late and is
    refused (it rewrites steps flown meanwhile). The planner drops it, queues its task again and
    replans from revision 1, as the fleet flies it: the task is flown and the mission completes.
    The planner learns it from the fleet's refusal, or (a fleet that does not report it) from its
    state: an agent at a step that revision 2 changes."""
    flying = []
    coord = MissionCoordinator(MissionModel(generate(15, 5, 2, 1, seed=1)),
                               PlannerSettings(method="greedy-construct", energy_margin=0.0),
                               clock=lambda: flying[0].fleet.t / SPEEDUP if flying else 0.0)
    coord.hold_wait_s = 0.0
    mission = InProcessMission(coord)
    flying.append(mission)
    f = mission.fleet
    while True:  # to the first recharge, with a task queued when it starts
        evs = f.advance(f.t + TICK_S)
        if any(e.type == "recharge_start" for e in evs):
            break
        mission.tell(evs)
        mission.look()
    assert coord.submit_tasks(NEW_TASK).results[0]["status"] == "queued"
    (job,) = mission.tell(evs).jobs
    horizon = job.horizon_s
    # the fleet shows its hold, then the link drops: revision 2 is planned but does not reach the fleet
    coord.on_fleet_state({**f.state_report(), "hold": {"t": horizon, "revision": 2}})
    assert [p.revision.number for p in coord.run_job(job).plans] == [2]
    unheard = []
    while f.next_event_time() is not None and f.next_event_time() < horizon - 1e-3:
        unheard += f.advance(horizon, before=True)
    while f.t < horizon + 1800.0:  # hold_timeout: the fleet flies on with revision 1 (BROKEN PROMISE)
        unheard += f.advance(f.t + TICK_S)
    assert f.revision == 1
    # the link is back: revision 2 arrives late and is refused, the fleet's events come in order
    rev = coord.model.current
    problems = f.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number)
    assert problems and {p["rule"] for p in problems} == {"plan_rewrites_history"} and f.revision == 1
    if not refusal_heard:
        f._pending_events = [e for e in f._pending_events if e.type != "violation"]
    mission.tell(unheard)
    results = fly(mission)
    assert "n0" in f.visited(), "the new task was never flown"
    assert coord.verdict == {"complete": True, "reason": None}
    assert f.revision == coord.model.current.number > 2  # numbered after the one the fleet refused
    assert any("revision(s) 2 dropped" in n for n in coord.model.notes), coord.model.notes
    (folded,) = [r for r in results if r.get("request_id") == "late-task"]  # folded again, into the one flown
    assert folded["status"] == "folded" and folded["revision"] == f.revision
    assert not coord.model.superseded  # the fleet flies the current revision: nothing to go back to
    res = simulate(f.instance, f.executed_for_check())
    assert res.feasible, res.violations
