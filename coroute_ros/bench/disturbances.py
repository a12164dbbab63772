"""Whole missions in a disturbed world, in-process (`coroute bench --suite disturbances`,
bench/disturbances.py): the mission model and the simulated fleet the nodes use, no DDS, so
hundreds of missions fit in minutes. New task points arrive at the second recharge event, as in
the demo.

Per mission: a disturbance preset (mission/disturbance.py) and seed, a battery reserve, and whether
replans start from what the fleet measured (`measured`: every recharge event replans from the
fleet's report with the learned vehicle estimate, mission/measured.py) or, as the planner did
before it learned the world, only when changes are queued and from the plan's own prediction.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass

from ..mission.disturbance import PRESETS, World
from ..mission.fleet import Fleet
from ..mission.measured import WorldEstimate
from ..mission.model import MissionModel
from ..problem.errors import InputError
from ..problem.generator import generate
from ..problem.params import VehicleParams

GEOMETRY_RESERVE = 0.2  # instances are drawn for the largest reserve swept, so every cell plans the same tasks
NEW_TASKS_AT_EVENT = 2
NEW_TASKS = 3


@dataclass
class MissionOutcome:
    complete: bool
    uavs_lost: int
    reserve_breaches: int
    mission_s: float
    replans: int
    failed_replans: int
    worst_margin: float  # lowest landing battery over the rating (negative: ran empty)
    wall_s: float
    latencies_s: list


def fleet_report(f: Fleet) -> dict:
    """What the mock fleet node publishes on fleet/state, from the simulated fleet."""
    agents = {}
    for name, a in f.agents.items():
        if a.dead:
            continue
        x, y = f.pose(name)[:2]
        info = {"kind": a.kind, "x": x, "y": y, "mode": a.mode, "step": a.k, "steps": len(a.route)}
        if a.kind == "uav":
            info["battery_j"] = f.battery(name)
        agents[name] = info
    return {"t": f.t, "revision": f.revision, "agents": agents}


def mission_instance(aerial, ground, uavs, ugvs, seed, reserve):
    inst = generate(aerial, ground, uavs, ugvs, seed=seed, params=VehicleParams(battery_reserve=GEOMETRY_RESERVE))
    return dataclasses.replace(inst, params=inst.params.with_reserve(reserve))


def new_tasks(inst, seed: int) -> str:
    from ..ros.demo import new_task_points
    return json.dumps({"op": "add", "tasks": new_task_points(inst, NEW_TASKS, seed)})


def run_mission(inst, preset: str, world_seed: int, measured: bool, plan_fn, budget_s: float = 1.0,
                max_events: int = 400) -> MissionOutcome:
    t0 = time.perf_counter()
    m = MissionModel(inst)
    job = m.initial_job()
    m.accept(job, plan_fn(job.instance, budget_s), 0.0, "plan")
    cur = m.current
    f = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed, world=World(PRESETS[preset], world_seed))
    estimate = WorldEstimate() if measured else None
    full = inst.params.uav_battery_j
    lost, events_seen, failed, latencies = 0, 0, 0, []
    worst = 1.0
    complete = False
    while events_seen < max_events:
        evs = f.advance(math.inf)
        ack = None
        for e in evs:
            d = e.to_dict()
            if e.type in ("visit", "recharge_start"):
                m.report_visit(e.data["point"])
            if e.type == "recharge_start":
                m.report_progress(e.data["ugv"], e.data["ugv_step"] + 1)
            if e.type == "landed":
                worst = min(worst, e.data["battery_j"] / full)
            if e.type == "battery_depleted":
                lost += 1
                worst = min(worst, -1.0)
                m.mark_lost(e.agent, "down: its battery ran empty")
            if estimate is not None:
                estimate.observe_event(d)
            if e.needs_ack:
                ack = e
        if ack is None:
            break
        events_seen += 1
        if ack.type == "routes_done":
            if m.has_pending():  # a lost UAV's tasks, queued with nothing left to fold them in
                horizon = ack.t
            else:
                complete = m.counts()["remaining"] == 0
                break
        else:
            if events_seen == NEW_TASKS_AT_EVENT:
                try:
                    m.submit_tasks(new_tasks(inst, world_seed))
                except InputError:
                    pass
            if not (m.has_pending() or measured):
                continue
            horizon = ack.data["end_s"]
        w = time.perf_counter()
        try:
            report = fleet_report(f) if measured else None
            job = m.prepare(horizon, report, estimate)
            rev = m.accept(job, plan_fn(job.instance, budget_s), 0.0, "plan")
        except InputError:
            failed += 1
            if ack.type == "routes_done":
                break
            continue
        latencies.append(time.perf_counter() - w)
        while f.next_event_time() is not None and f.next_event_time() < horizon - 1e-3:
            for e in f.advance(horizon, before=True):
                if e.type == "battery_depleted":
                    lost += 1
                    m.mark_lost(e.agent, "down: its battery ran empty")
                if e.type in ("visit", "recharge_start"):
                    m.report_visit(e.data["point"])
                if estimate is not None:
                    estimate.observe_event(e.to_dict())
        if f.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number):
            failed += 1
            break
    ex = f.executed()
    breaches = sum(1 for v in f.violations if v["rule"] == "battery_reserve")
    return MissionOutcome(complete, lost, breaches, float(ex.mission_time_s), m.replans, failed, worst,
                          time.perf_counter() - t0, latencies)


def planner(method: str, samples: int = 128):
    """plan_fn(instance, seconds) of a registry method, under the planner contract."""
    from ..planners import registry

    fn = registry.get_planner(method)
    if method.startswith("drl"):
        return lambda inst, budget: fn(inst, samples=samples, time_limit=budget)
    if method.startswith("bilevel"):
        return lambda inst, budget: fn(inst, time_limit=budget)
    return lambda inst, budget: fn(inst)
