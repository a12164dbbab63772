"""Whole missions in a disturbed world, in-process (`coroute bench --suite disturbances`,
bench/disturbances.py): the planner node's coordinator (mission/coordinator.py) and the mock
fleet's body (mission/fleet.py), with no DDS between them, so hundreds of missions fit in minutes.

The fleet runs in steps of `TICK_S` mission seconds; after each, the coordinator hears its events
and its state and ticks (the watch looks then), as the nodes do at their own rates. New task
points arrive at the second recharge event, as in the demo. A mission is one disturbance preset
and seed (mission/disturbance.py) and one set of planner settings (`PlannerSettings`: the battery
reserve, the watch, planning from measurement).
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass

from ..mission.coordinator import MissionCoordinator, Outbox, PlannerSettings
from ..mission.disturbance import PRESETS, World
from ..mission.fleet import Fleet
from ..mission.link import EventOutbox
from ..mission.model import MissionModel
from ..problem.generator import generate
from ..problem.params import VehicleParams

GEOMETRY_RESERVE = 0.2  # instances are drawn for the largest reserve swept, so every cell plans the same tasks
NEW_TASKS_AT_EVENT = 2
NEW_TASKS = 3
TICK_S = 30.0  # mission seconds between the coordinator's looks at the fleet
CLOCK_SPEEDUP = 10.0  # mission seconds per "wall" second of the coordinator's clock (its fleet-speed estimate)
MAX_TICKS = 20000


@dataclass
class MissionOutcome:
    complete: bool
    uavs_lost: int
    reserve_breaches: int
    mission_s: float
    replans: int
    watch_replans: int
    failed_replans: int
    worst_margin: float  # lowest landing battery over the rating (-1: a UAV ran empty)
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
    return {"t": f.t, "revision": f.revision, "agents": agents, "stalled": f.stalled()}


def mission_instance(aerial, ground, uavs, ugvs, seed):
    """(instance, new-task message): drawn within the reach of the largest reserve swept."""
    from ..ros.demo import new_task_points

    inst = generate(aerial, ground, uavs, ugvs, seed=seed, params=VehicleParams(battery_reserve=GEOMETRY_RESERVE))
    tasks = json.dumps({"op": "add", "tasks": new_task_points(inst, NEW_TASKS, seed)})
    return dataclasses.replace(inst, params=inst.params.with_reserve(0.0)), tasks


def run_mission(inst, new_tasks: str, preset: str, world_seed: int, settings: PlannerSettings,
                plan_fn=None) -> MissionOutcome:
    """One whole mission; `plan_fn(instance, seconds) -> (plan, method)` (default: the settings' method)."""
    t0 = time.perf_counter()
    f_box = [None]
    coord = MissionCoordinator(MissionModel(inst), dataclasses.replace(settings),
                               clock=lambda: (f_box[0].t if f_box[0] else 0.0) / CLOCK_SPEEDUP)
    coord.hold_wait_s = 0.0  # the fleet below holds as it is told: nothing to wait for
    for job in coord.start().jobs:
        coord.run_job(job, plan_fn)
    cur = coord.model.current
    f = f_box[0] = Fleet(cur.instance, cur.plan, cur.effective_s, cur.committed, world=World(PRESETS[preset], world_seed))
    link = EventOutbox()
    full = inst.params.uav_battery_j
    stats = {"lost": 0, "worst": 1.0, "events_waited": 0, "failed": 0, "watch": 0}

    def tell(events) -> Outbox:
        out = Outbox()
        for e in events:
            if e.type == "landed":
                stats["worst"] = min(stats["worst"], e.data["battery_j"] / full)
            if e.type == "battery_depleted":
                stats["lost"] += 1
                stats["worst"] = -1.0
            out.extend(coord.on_event(link.add(e.to_dict())))
        out.extend(coord.flush_acks())
        for sync in out.syncs:
            link.ack(sync["run"], sync["acked"])
        return out

    idle = 0
    for _ in range(MAX_TICKS):
        evs = f.advance(f.t + TICK_S)
        waited = [e for e in evs if e.needs_ack]
        out = tell(evs)
        if waited:
            stats["events_waited"] += 1
            if stats["events_waited"] == NEW_TASKS_AT_EVENT and not out.jobs:
                out.extend(coord.submit_tasks(new_tasks))
        out.extend(coord.on_fleet_state(fleet_report(f)))
        out.extend(coord.tick())
        if not out.jobs and waited and waited[-1].type == "routes_done":
            if coord.verdict is not None or not coord.model.has_pending():
                break
        for job in out.jobs:
            stats["watch"] += bool(job.reason and "predicted" in job.reason)
            done = coord.run_job(job, plan_fn)
            if not done.plans:
                stats["failed"] += 1
                continue
            rev = done.plans[-1].revision
            while f.next_event_time() is not None and f.next_event_time() < job.horizon_s - 1e-3:
                tell(f.advance(job.horizon_s, before=True))
            if f.load(rev.instance, rev.plan, rev.effective_s, rev.committed, rev.number):
                stats["failed"] += 1
        idle = idle + 1 if f.stalled() and not out.jobs and not evs else 0
        if (f.stalled() and not out.jobs and coord.verdict is not None) or idle > 5:
            break  # over, or nothing moves and nothing will (a UAV waits for one that is down)
    ex = f.executed()
    breaches = sum(1 for v in f.violations if v["rule"] == "battery_reserve")
    complete = bool(coord.verdict and coord.verdict.get("complete"))
    return MissionOutcome(complete, stats["lost"], breaches, float(ex.mission_time_s), coord.model.replans,
                          stats["watch"], stats["failed"], stats["worst"], time.perf_counter() - t0,
                          list(coord.latencies[1:]))
