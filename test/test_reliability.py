"""Reliability without ROS: a UGV that dies with UAVs bound for it (their recharges are released and
replanned on another UGV), a team that can no longer finish, and the fleet's record surviving a
restart from its state file."""
import functools
import json
import math

import pytest

from coroute_ros.mission.coordinator import MissionCoordinator
from coroute_ros.mission.fleet import WAITING, Fleet, fleet_from_dict, fleet_to_dict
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
