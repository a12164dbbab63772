"""A long mission for soak tests: the planner node's coordinator and the simulated fleet (no ROS),
with task insertions at every recharge event and a team change every few replans, replanned with
greedy-construct (or any registry method). Records, per replan, the wall latency of the replan
(the coordinator's whole replan job, as the planner node runs it) and the process's resident memory.

Used by bench/soak.py (long, CSV and PNG) and test/bench/test_soak.py (bounded); the mission runs in
process (bench/in_process.py)."""
from __future__ import annotations

import gc
import json
import math
import random
import time
from dataclasses import dataclass, field

from ..mission.coordinator import MissionCoordinator, PlannerSettings
from ..mission.model import MissionModel
from ..problem.generator import generate
from .in_process import InProcessMission


def rss_mb() -> float:
    """Resident set size of this process in MB, from /proc/self/status (VmRSS); NaN where unavailable."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return math.nan


@dataclass
class SoakResult:
    rows: list = field(default_factory=list)  # dicts: replan, sim_t, latency_s, rss_mb, tasks, open, uavs, ugvs
    inserted: int = 0
    team_changes: int = 0
    refused: int = 0
    failed_replans: int = 0
    failures: list = field(default_factory=list)
    wall_s: float = 0.0
    complete: bool = False
    feasible: bool | None = None
    stopped: str = ""

    def summary(self, warmup: int = 10) -> dict:
        rows = self.rows[warmup:] if len(self.rows) > 2 * warmup else self.rows
        q = max(1, len(rows) // 4)
        first, last = rows[:q], rows[-q:]

        def med(xs):
            xs = sorted(xs)
            return xs[len(xs) // 2] if xs else math.nan

        return {"replans": len(self.rows), "inserted": self.inserted, "team_changes": self.team_changes,
                "refused": self.refused, "failed_replans": self.failed_replans, "wall_s": round(self.wall_s, 2),
                "complete": self.complete, "feasible": self.feasible, "stopped": self.stopped,
                "rss_start_mb": round(rows[0]["rss_mb"], 1) if rows else None,
                "rss_end_mb": round(rows[-1]["rss_mb"], 1) if rows else None,
                "rss_max_mb": round(max(r["rss_mb"] for r in rows), 1) if rows else None,
                "latency_first_quarter_median_s": round(med([r["latency_s"] for r in first]), 5),
                "latency_last_quarter_median_s": round(med([r["latency_s"] for r in last]), 5),
                "bookkeeping_first_quarter_median_s": round(med([r["bookkeeping_s"] for r in first]), 5),
                "bookkeeping_last_quarter_median_s": round(med([r["bookkeeping_s"] for r in last]), 5),
                "open_tasks_max": max((r["open"] for r in self.rows), default=0)}


def run_soak(insertions: int = 300, team_changes: int = 30, per_event: int = 3, team_every: int | None = None,
             seed: int = 0, method: str = "greedy-construct", wall_limit_s: float = 600.0, max_open: int = 25,
             progress=None) -> SoakResult:
    """Play one long mission: `insertions` new aerial tasks, up to `per_event` at each recharge event
    while fewer than `max_open` tasks are open (so each replan has a problem of about the same size,
    and a latency trend means the bookkeeping grows, not the problem), and
    `team_changes` team changes (add/remove a UAV or a UGV, the team kept within 2..4 UAVs and 1..3
    UGVs), one every `team_every` replans (default: spread over the insertions). Stops when both
    budgets are spent and the mission completes, or at `wall_limit_s`."""
    from ..methods import registry

    planner = registry.get_planner(method)
    plan_s = [0.0]  # of the last replan: the planner's own time

    def plan_fn(inst, time_limit):
        w = time.perf_counter()
        plan = planner(inst)
        plan_s[0] = time.perf_counter() - w
        return plan, method

    rnd = random.Random(seed)
    base = generate(15, 6, 2, 1, seed=seed)
    coord = MissionCoordinator(MissionModel(base), PlannerSettings(method=method))
    m = coord.model
    mission = InProcessMission(coord, plan_fn)
    f, tell = mission.fleet, mission.tell

    ground = [t for t in base.tasks if t.is_ground]
    reach = 0.4 * base.params.range_m
    team_every = team_every or max(1, (insertions // max(1, per_event)) // max(1, team_changes))
    res = SoakResult()
    n_uav, n_ugv = 2, 1
    t0 = time.perf_counter()
    events = 0
    while True:
        if time.perf_counter() - t0 > wall_limit_s:
            res.stopped = f"wall limit {wall_limit_s:.0f} s"
            break
        evs = f.advance(math.inf)
        waited = [i for i, e in enumerate(evs) if e.needs_ack]
        if not waited:
            tell(evs)
            break
        e = evs[waited[-1]]
        answered = tell(evs[:waited[-1]])  # an earlier event waited on at the same time may start the replan
        events += 1
        # inputs, as a user would send them, before the coordinator answers the event the fleet waits on
        for _ in range(max(0, min(per_event, insertions - res.inserted, max_open - m.counts()["remaining"]))):
            g = rnd.choice(ground)
            a, r = rnd.uniform(0, 2 * math.pi), reach * math.sqrt(rnd.random())
            tid = f"s{res.inserted}"
            text = json.dumps({"op": "add", "tasks": [{"id": tid, "kind": "aerial", "x": g.x + r * math.cos(a),
                                                       "y": g.y + r * math.sin(a)}]})
            if coord.submit_tasks(text).results[0]["status"] == "refused":
                res.refused += 1
            else:
                res.inserted += 1
        if res.team_changes < team_changes and events % team_every == 0:
            kind = ("uavs", "ugvs")[res.team_changes % 4 // 2]
            grow = res.team_changes % 2 == 0
            names = list(m.team.uavs if kind == "uavs" else m.team.ugvs)
            lo, hi = (2, 4) if kind == "uavs" else (1, 3)
            if (grow and len(names) >= hi) or (not grow and len(names) <= lo):
                grow = not grow
            if grow:
                if kind == "uavs":
                    name, n_uav = f"uav{n_uav}", n_uav + 1
                else:
                    name, n_ugv = f"ugv{n_ugv}", n_ugv + 1
                text = json.dumps({"op": "add", kind: [name]})
            else:
                text = json.dumps({"op": "remove", kind: [names[0]]})
            if coord.submit_team(text).results[0]["status"] == "refused":
                res.refused += 1
            else:
                res.team_changes += 1
        answered.extend(tell(evs[waited[-1]:]))
        if answered.jobs:
            stop = None
            for job, done, latency, problems in mission.run_jobs(answered.jobs):
                horizon = job.horizon_s
                if not done.plans:
                    res.failed_replans += 1
                    res.failures.append(f"t={horizon:.0f} ({e.type}): {(m.last_refusal or {}).get('reason')}")
                    if e.type == "routes_done":
                        stop = "a replan at the end was refused"
                        break
                    continue
                rev = done.plans[-1].revision
                if problems:
                    stop = f"fleet refused revision {rev.number}: {problems[0]['message']}"
                    break
                if len(res.rows) % 20 == 0:
                    gc.collect()  # now and then (a full collection is slow with big libraries loaded)
                c = m.counts()
                res.rows.append({"replan": rev.number - 1, "sim_t": round(horizon, 1), "latency_s": latency,
                                 "plan_s": plan_s[0], "bookkeeping_s": latency - plan_s[0],
                                 "rss_mb": rss_mb(), "tasks": c["tasks"], "open": c["remaining"],
                                 "uavs": len(m.team.uavs), "ugvs": len(m.team.ugvs)})
                if progress is not None:
                    progress(res)
            if stop:
                res.stopped = stop
                break
            continue
        if e.type == "routes_done":
            res.complete = bool(coord.verdict and coord.verdict["complete"])
            if not res.complete:
                res.stopped = f"the fleet ran every route with {m.counts()['remaining']} task(s) not reported visited"
            break
    res.wall_s = time.perf_counter() - t0
    if res.complete:
        from ..simulation.simulator import simulate

        res.feasible = simulate(f.instance, f.executed_for_check()).feasible and not f.violations
    return res
