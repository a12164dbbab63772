"""The mission as the planner node sees it, with no ROS in it.

- `submit_tasks` / `submit_team` validate a message against the mission *as it will be once the
  queued changes are in* and queue it, or raise `MessageError` naming the field; a refused message
  changes nothing. A repeated task id with the same coordinates is accepted and changes nothing.
- `prepare(horizon_s)` folds the queued changes into a planning job: an `Instance` with `state`
  (docs/PROBLEM.md section 3) at the horizon, built from the committed prefixes of the current plan.
  From the fleet's report it may turn a UAV around in the air (`_turns`): the visit it flies to is
  given up, and its leg ends at a waypoint, an aerial task where it will be at the horizon.
- `accept(job, plan)` joins committed prefixes and the new plan into the whole-mission plan, and
  makes it current only if `simulate()` finds both the new part and the whole mission feasible.
- `drop_to(number)` goes back to an earlier revision that the fleet flies on, when it cannot take
  the ones after it (it went past their horizon without them): their changes are queued again.

The whole-mission instance (`mission_instance`) holds every task and every agent that has been in
the team; agents that joined later start at the depot at their join time (a `state` at time 0), so
the whole executed mission can be checked with `coroute check` afterwards.
"""
from __future__ import annotations

import dataclasses
import math
import threading
import time
from dataclasses import dataclass, field

from ..problem.errors import InputError
from ..problem.instance import (AERIAL, GROUND, Instance, MissionState, Task, Team, UavState,
                                UgvState, aerial_position)
from ..simulation.plan import RECHARGE, VISIT, Plan, Step
from ..problem.params import MAX_BATTERY_RESERVE
from ..problem.rules import Rules, rules_of
from ..simulation.simulator import StepTiming, simulate
from .commit import Commitment, commitment, recharge_pairs, state_after
from .measured import UNMEASURED_RESERVE, draw_ahead, leg_rate, measured_state
from .messages import MessageError, TaskMessage, TeamMessage, parse_task_message, parse_team_message

ROAD_TOLERANCE_M = 1.0
HISTORY_KEEP = 3  # revisions kept in memory besides the first
NOTES_KEEP = 100
_CACHED = ("flight_distances", "positions", "is_ground", "ground_indices", "road_nodes")
TURN_MIN_M = 100.0  # a UAV this close to the point it flies to at the horizon is not turned around: it is there


@dataclass
class Change:
    seq: int
    kind: str  # "tasks" | "team"
    msg: object
    received_s: float  # wall clock


@dataclass
class Job:
    revision: int  # the revision this job will become
    horizon_s: float
    instance: Instance  # planning instance, with state at the horizon
    counts: dict  # committed steps per agent of the current whole-mission plan
    last_seq: int  # changes folded in: seq <= last_seq
    team: Team
    tasks: list
    joined: dict
    retired: set
    notes: list = field(default_factory=list)
    commit: Commitment | None = None  # with converted/released steps (lost UGVs)
    prefix_plan: Plan | None = None  # the committed prefixes, converted steps as visits
    prefix_tl: dict | None = None
    whole: Instance | None = None  # the whole-mission instance this job makes
    measured: bool = False  # planned from the fleet's report or measured vehicles, not the plan's prediction
    waypoints: tuple = ()  # ids of the waypoints where UAVs turned around in the air end their leg


@dataclass
class Revision:
    number: int
    effective_s: float
    plan: Plan  # whole mission
    instance: Instance  # whole mission
    committed: dict
    mission_time_s: float
    timelines: dict
    latency_s: float = 0.0
    method: str = ""
    new_tasks: tuple = ()


@dataclass
class Superseded:
    """A revision that a later one superseded before the fleet was seen flying the later one, with
    the mission as it was then: what `drop_to` goes back to."""

    revision: Revision
    tasks: list
    team: Team
    joined: dict
    retired: set
    all_uavs: list
    all_ugvs: list
    waited: bool
    folded: list  # Change: what the revision after it folded in (queued again when it is dropped)


class MissionModel:
    def __init__(self, base: Instance):
        if base.state is not None:
            raise InputError("instance.state",
                             "the planner starts missions from the depot; give an instance without state")
        self.base = base
        self.lock = threading.RLock()
        self.tasks = list(base.tasks)  # folded in, in order
        self.team = base.team
        self.joined = {}  # agent -> join time (s), for agents added after the start
        self.retired = set()  # agents that left the team (names are not reused)
        self.all_uavs = list(base.team.uavs)
        self.all_ugvs = list(base.team.ugvs)
        self.pending: list = []  # Change
        self.folded: list = []  # Change: those the last accepted revision folded in
        self._seq = 0
        self.current: Revision | None = None
        self.history: list = []  # Revision: the first and the last HISTORY_KEEP (memory stays flat)
        # Superseded, oldest first: the revisions before the current one down to the one the fleet was last
        # seen flying (at most HISTORY_KEEP); `flown` forgets them as the fleet takes the later ones
        self.superseded: list = []
        self.last_number = 0  # the highest revision number given out, a dropped one's too: the next is above it
        self.replans = 0  # revisions after the first
        self.waited = False  # some agent has waited in the realistic timeline: no whole-mission time claim
        self.last_refusal: dict | None = None
        self.notes: list = []
        self.reported_visited: set = {base.depot}
        self.lost: set = set()  # agents marked lost (silent too long): removed, their unreported visits redone
        # agent -> steps the fleet reported it has done, a recharge under way included (events or state):
        # where a lost agent's route ends (it does what it has started, nothing more)
        self.progress: dict = {}
        self.error: str | None = None  # the remaining team cannot finish the mission (set, never cleared)
        self.energy_margin = 0.0  # plans draw this much more per metre than the vehicles do (planning_params)
        self.reserve_from_noise = False  # plans keep the reserve the measured noise needs, not less than the floor
        # aerial tasks that are where a UAV turned around in the air (`_turns`): no task to serve, visited once
        self.waypoints: set = set()

    # ---- the mission once queued changes are in ---------------------------------------------
    def _projected(self):
        """(tasks by id, uavs, ugvs) once every queued change is folded in."""
        tasks, removed, uavs, ugvs = self._folded()
        return {tid: t for tid, t in tasks.items() if tid not in removed}, uavs, ugvs

    def _folded(self):
        """(tasks by id, the ids of those the changes remove, uavs, ugvs): every queued change folded
        in, in order (the removed tasks stay among the tasks, where they were: a committed one is kept)."""
        tasks, removed = {t.id: t for t in self.tasks}, set()
        uavs, ugvs = list(self.team.uavs), list(self.team.ugvs)
        for c in self.pending:
            if c.kind != "tasks":
                uavs, ugvs = _apply_team(c.msg, uavs, ugvs)
            elif c.msg.op == "add":
                for t in c.msg.tasks:
                    if t.id in removed:  # removed, then added again: the latest
                        tasks.pop(t.id)
                        removed.discard(t.id)
                    tasks.setdefault(t.id, t)
            else:
                removed.update(tid for tid in c.msg.ids if tid in tasks)
        return tasks, removed, uavs, ugvs

    def projected_team(self) -> tuple:
        """(uavs, ugvs) once every queued change is in."""
        with self.lock:
            _, uavs, ugvs = self._projected()
            return uavs, ugvs

    def visited_or_committed(self) -> set:
        done = set(self.reported_visited)
        cur = self.current
        if cur is not None:
            for a, steps in {**cur.plan.uavs, **cur.plan.ugvs}.items():
                done.update(s.point for s in steps[:cur.committed.get(a, 0)])
        return done

    # ---- input ----------------------------------------------------------------------------
    def submit_tasks(self, text, request_id: str | None = None) -> dict:
        """Validate and queue a task message; returns {"queued": n, "unchanged": m}. `request_id`
        names the change when the message does not (its results echo it)."""
        return self._submit("tasks", parse_task_message, self._submit_tasks, text, request_id)

    def _submit(self, topic: str, parse, submit, text, request_id):
        """Parse and queue one message under the lock; a refusal is recorded (the status shows it) and raised."""
        with self.lock:
            try:
                return submit(_named(parse(text), request_id))
            except MessageError as e:
                self._refuse(topic, e)
                raise

    def _submit_tasks(self, msg: TaskMessage) -> dict:
        tasks, _, _ = self._projected()
        if msg.op == "remove":
            done = self.visited_or_committed()
            for i, tid in enumerate(msg.ids):
                if tid not in tasks:
                    raise MessageError(f"ids[{i}]", f"no task {tid!r}")
                if tid == self.base.depot:
                    raise MessageError(f"ids[{i}]", f"{tid!r} is the depot")
                if tid in done:
                    raise MessageError(f"ids[{i}]", f"task {tid!r} is already visited or committed")
            remaining = [t for t in tasks.values() if t.id not in msg.ids]
            ground = [t for t in remaining if t.kind == GROUND]
            for t in remaining:
                if t.kind == AERIAL and not self._reachable(t.x, t.y, ground):
                    raise MessageError("ids", f"removing these would leave aerial task {t.id!r} out of reach")
            self._queue("tasks", msg)
            return {"queued": len(msg.ids), "unchanged": 0}
        new, same = [], 0
        for i, spec in enumerate(msg.tasks):
            t = self._task_from_spec(spec, f"tasks[{i}]")
            old = tasks.get(t.id)
            if old is not None:
                if _same_task(old, t):
                    same += 1
                    continue
                raise MessageError(f"tasks[{i}].id", f"id {t.id!r} is already used by a task at other coordinates "
                                   f"({_where(old)}); ids are stable, use a new id")
            new.append(t)
        ground = [t for t in tasks.values() if t.kind == GROUND] + [t for t in new if t.kind == GROUND]
        for i, t in enumerate(new):
            if t.kind == AERIAL and not self._reachable(t.x, t.y, ground):
                half = rules_of(self.base).task_radius_m
                raise MessageError(f"tasks[{msg.tasks.index(next(s for s in msg.tasks if s.id == t.id))}]",
                                   f"aerial task {t.id!r} at ({t.x:.0f}, {t.y:.0f}) is out of every UAV's reach: "
                                   f"farther than {half:.0f} m from every ground point")
        if new:
            self._queue("tasks", TaskMessage("add", tuple(new), request_id=msg.request_id))
        return {"queued": len(new), "unchanged": same}

    def _task_from_spec(self, spec, fld: str) -> Task:
        roads = self.base.roads
        if spec.kind == AERIAL:
            if spec.lat is not None:  # a real map: latitude/longitude to the map frame (refused off the area)
                x, y = aerial_position({"lat": spec.lat, "lon": spec.lon,
                                        **({"x": spec.x, "y": spec.y} if spec.x is not None else {})},
                                       fld, self.base.geo)
                return Task(spec.id, AERIAL, float(x), float(y))
            return Task(spec.id, AERIAL, spec.x, spec.y)
        node = spec.road_node
        if node is not None:
            if not 0 <= node < roads.size:
                raise MessageError(f"{fld}.road_node", f"ground task {spec.id!r} is off the road: no road node {node} "
                                   f"(nodes 0..{roads.size - 1})")
            x, y = roads.nodes[node]
            if spec.x is not None and math.hypot(spec.x - x, spec.y - y) > ROAD_TOLERANCE_M:
                raise MessageError(fld, f"x, y ({spec.x:.0f}, {spec.y:.0f}) are not at road node {node}")
        else:
            node = roads.node_of_position(spec.x, spec.y, ROAD_TOLERANCE_M)
            if node is None:
                raise MessageError(fld, f"ground task {spec.id!r} at ({spec.x:.0f}, {spec.y:.0f}) is off the road "
                                   f"network: no road node within {ROAD_TOLERANCE_M:.0f} m")
        depot_node = self.base.task(self.base.depot).road_node
        if not math.isfinite(roads.distance(depot_node, node)):
            raise MessageError(f"{fld}.road_node", f"road node {node} is not connected to the depot")
        x, y = roads.nodes[node]
        return Task(spec.id, GROUND, float(x), float(y), int(node))

    def _reachable(self, x, y, ground) -> bool:
        return rules_of(self.base).within_reach(min((math.hypot(x - g.x, y - g.y) for g in ground), default=math.inf))

    def submit_team(self, text, request_id: str | None = None) -> dict:
        """Validate and queue a team message (as submit_tasks)."""
        return self._submit("team", parse_team_message, self._submit_team, text, request_id)

    def _submit_team(self, msg: TeamMessage) -> dict:
        _, uavs, ugvs = self._projected()
        for key, names in (("uavs", msg.uavs), ("ugvs", msg.ugvs)):
            for i, n in enumerate(names):
                fld = f"{key}[{i}]"
                if n in self.retired:
                    raise MessageError(fld, f"{n!r} has left the team earlier; names are not reused")
                other = ugvs if key == "uavs" else uavs
                if n in other or (key == "uavs" and n in self.all_ugvs) or (key == "ugvs" and n in self.all_uavs):
                    raise MessageError(fld, f"{n!r} is a {'UGV' if key == 'uavs' else 'UAV'}")
                mine = uavs if key == "uavs" else ugvs
                if msg.op == "remove" and n not in mine:
                    raise MessageError(fld, f"{n!r} is not in the team")
        new_uavs, new_ugvs = _apply_team(msg, uavs, ugvs)
        if not new_uavs:
            raise MessageError("uavs", "the team would have no UAV: at least one UAV is needed")
        if not new_ugvs:
            raise MessageError("ugvs", "the team would have no UGV: at least one UGV is needed")
        if (new_uavs, new_ugvs) == (uavs, ugvs):
            return {"queued": 0, "unchanged": 1}
        self._queue("team", msg)
        return {"queued": 1, "unchanged": 0}

    def _queue(self, kind, msg):
        self._seq += 1
        self.pending.append(Change(self._seq, kind, msg, time.time()))

    def _refuse(self, topic: str, e: InputError, extra: str = ""):
        self.last_refusal = {"topic": topic, "field": e.field, "reason": e.reason + extra,
                             "time": round(time.time(), 3)}

    def refuse(self, topic: str, fld: str, reason: str):
        with self.lock:
            self._refuse(topic, InputError(fld, reason))

    def mark_lost(self, name: str, reason: str) -> bool:
        """Queue the removal of an agent that went silent; its committed but unreported visits will be
        planned again. False (and a note) when it cannot leave: the last UAV or UGV, or not in the team."""
        with self.lock:
            _, uavs, ugvs = self._projected()
            if name in self.lost or (name not in uavs and name not in ugvs):
                return False
            kind = "uavs" if name in uavs else "ugvs"
            if (uavs if kind == "uavs" else ugvs) == [name]:
                what = kind[:-1].upper()
                rev = self.current.number if self.current is not None else None
                self.error = (f"{name}, the last {what}, is {reason}: the remaining team cannot finish the mission "
                              f"(no {what} left); keeping revision {rev} as the best partial plan")
                self.notes.append(self.error)
                self.lost.add(name)
                return False
            self.lost.add(name)
            self.notes.append(f"{name} is {reason}: marked lost, its tasks are reassigned at the next recharge event")
            self._queue("team", TeamMessage("remove", **{kind: (name,)}))
            return True

    # ---- planning ---------------------------------------------------------------------------
    def planning_params(self, estimate=None, notes: list | None = None):
        """The vehicles a plan is made for: the model's, or as `estimate` (mission/measured.py) measured
        them, drawing a margin more per metre (the noise of a leg grows with its length; the reserve
        is what is left whatever the leg): `energy_margin` until the estimate has measured the noise,
        then what it measured. The reserve: the model's, or with `reserve_from_noise` what the
        measured noise needs above it (WorldEstimate.battery_reserve; UNMEASURED_RESERVE until then);
        kept where every task can be served with it (else the largest that can, said in `notes`)."""
        p = estimate.planning_params(self.base.params) if estimate is not None else self.base.params
        margin = self.energy_margin if estimate is None else estimate.energy_margin(self.base.params,
                                                                                    self.energy_margin)
        if margin:
            p = dataclasses.replace(p, uav_power_w=p.uav_power_w * (1.0 + margin))
        if self.reserve_from_noise:
            # the operator's reserve is the floor; above it, what the noise measured so far needs
            floor = self.base.params.battery_reserve
            reserve = (max(floor, UNMEASURED_RESERVE) if estimate is None
                       else estimate.battery_reserve(self.base.params, floor))
            if reserve != p.battery_reserve:
                p = p.with_reserve(min(reserve, 0.9 * MAX_BATTERY_RESERVE))
        if p is not self.base.params:
            # a world worse than every task allows is planned at the edge: the farthest task just reachable
            edge_epm = 0.999 * Rules(p).reaching_energy_per_m(self._farthest_task_m())
            if p.energy_per_m > edge_epm:
                if notes is not None:
                    notes.append(f"the vehicles as measured draw {p.energy_per_m:.2f} J/m, more than the farthest task "
                                 f"allows: planned with {edge_epm:.2f} J/m and no reserve")
                p = dataclasses.replace(p, uav_power_w=edge_epm * p.uav_speed)
            most = self.largest_reserve(p)
            if most < p.battery_reserve:
                if notes is not None:
                    notes.append(f"the vehicles as planned ({p.energy_per_m:.2f} J/m) reach the farthest task only "
                                 f"keeping {most:.1%} of the battery: this plan keeps that, not "
                                 f"{p.battery_reserve:.1%}")
                p = p.with_reserve(most)
        return p

    def initial_job(self) -> Job:
        with self.lock:
            notes = []
            params = self.planning_params(notes=notes)
            if params is self.base.params:
                return Job(1, 0.0, self.base, {}, self._seq, self.team, list(self.tasks), {}, set())
            # planned with a margin, flown (and checked as a whole) by the model
            return Job(1, 0.0, dataclasses.replace(self.base, params=params), {}, self._seq, self.team,
                       list(self.tasks), {}, set(), notes, whole=self.base, measured=True)

    def has_pending(self) -> bool:
        with self.lock:
            return bool(self.pending)

    def next_number(self) -> int:
        """The number of the next revision: above every one given out, so a fleet that has seen a
        dropped one still takes it."""
        with self.lock:
            return max(self.last_number, 0 if self.current is None else self.current.number) + 1

    def prepare(self, horizon_s: float, report: dict | None = None, estimate=None) -> Job:
        """A planning job folding every queued change in at `horizon_s`; InputError if the result
        is not a valid instance (the changes stay queued). `report` (the fleet state message) and
        `estimate` (mission/measured.WorldEstimate): plan from what the fleet measured; a UAV that
        could not fly its committed steps keeping the reserve is turned around in the air (`_turns`)."""
        with self.lock:
            cur = self.current
            assert cur is not None, "no current plan"
            last_seq = self._seq
            tasks, removed, uavs, ugvs = self._folded()
            notes = []
            leaving = frozenset(set(self.team.uavs) - set(uavs) - self.lost)  # they fly on to their next landing
            lost_done = self._lost_done(cur.plan)
            flown = report if report is not None and report.get("revision") == cur.number else None
            started = _started(flown)
            com = commitment(cur.plan, cur.timelines, horizon_s, leaving, lost_done, started=started)
            params = self.planning_params(estimate, notes)
            ground = [t for t in tasks.values() if t.kind == GROUND]
            turned = {}
            if flown is not None:
                # a UAV turned around gives up the steps from its leg under way on: a UGV bound for its recharge
                # is released; a turn that would take a recharge from another UAV as well is not made
                for u, turn_at in self._turns(cur, com.counts, horizon_s, flown, params, ground,
                                              leaving | self.lost | set(com.converted), set(tasks)).items():
                    trial = commitment(cur.plan, cur.timelines, horizon_s, leaving, lost_done,
                                       {**{v: t[0] for v, t in turned.items()}, u: turn_at[0]}, started)
                    if trial.converted == com.converted:
                        turned[u], com = turn_at, trial
            counts = com.counts
            pplan, ptl = com.prefixes(cur.plan, cur.timelines)
            for u, ku in sorted(com.converted.items()):
                p = pplan.uavs[u][ku].point
                notes.append(f"{u} was bound for a recharge at {p} on a lost UGV: it lands at {p} without it and "
                             "is planned again from there")
            for g, kg in sorted(com.released.items()):
                p = cur.plan.ugvs[g][kg].point
                notes.append(f"{g} was bound for a recharge at {p} that will not happen: released there")
            for u, (k, waypoint, timing) in sorted(turned.items()):
                tasks[waypoint.id] = waypoint
                counts[u] = k + 1
                pplan.uavs[u] = pplan.uavs[u][:k] + [Step(VISIT, waypoint.id)]
                ptl[u] = ptl[u][:k] + [timing]
                notes.append(f"{u} is turned around in the air: its leg to {cur.plan.uavs[u][k].point} ends at "
                             f"waypoint {waypoint.id} ({waypoint.x:.0f}, {waypoint.y:.0f}) at {horizon_s / 60:.1f} "
                             f"min with {timing.battery_j / 1000:.1f} kJ, and it is planned from there")
            done = set()
            for a, steps in {**pplan.uavs, **pplan.ugvs}.items():
                done.update(s.point for s in steps)
            # visits a lost agent was committed to count only if the fleet reported them
            trusted = set(self.reported_visited) | {self.base.depot}
            for a, steps in {**pplan.uavs, **pplan.ugvs}.items():
                if a not in self.lost:
                    trusted.update(s.point for s in steps)
            for tid in sorted(self.waypoints & set(tasks) - done - self.reported_visited):
                tasks.pop(tid)  # its UAV did not get there (lost before it): no point to visit
            for tid in sorted(removed):
                if tid in done:
                    notes.append(f"task {tid} was already committed when its removal was folded in; kept")
                else:
                    tasks.pop(tid)
            joined = dict(self.joined)
            for a in set(uavs) | set(ugvs):
                if a not in self.all_uavs and a not in self.all_ugvs:
                    joined[a] = horizon_s
            task_list = list(tasks.values())
            team = Team(tuple(uavs), tuple(ugvs))
            full = self._whole_instance(task_list, joined, team)
            cut = set(com.converted) | set(turned)  # routes that end differently from the current plan's
            splan = Plan(cur.plan.instance, {u: (pplan.uavs[u] if u in cut else s)
                                             for u, s in cur.plan.uavs.items()}, dict(cur.plan.ugvs))
            stl = {a: (ptl[a] if a in cut else tl) for a, tl in cur.timelines.items()}
            state, visited = state_after(full, splan, stl, counts, horizon_s, uavs, ugvs,
                                         {a: t for a,
                                          t in joined.items() if a not in cur.plan.uavs and a not in cur.plan.ugvs})
            for g, kg in com.released.items():
                if g in state.ugvs:
                    node = full.task(cur.plan.ugvs[g][kg].point).road_node
                    state.ugvs[g] = UgvState(node, max(cur.timelines[g][kg].arrive_s, horizon_s))
            measured = params is not self.base.params
            if flown is not None:
                state, said = measured_state(full, state, splan, stl, counts, report, params)
                notes.extend(said)
                measured = True
                for u in turned:  # at its waypoint at the horizon, as the report's velocity puts it
                    state.uavs[u] = UavState(state.uavs[u].at, horizon_s, state.uavs[u].battery_j)
            if measured:
                state = self._within_reach(state, params, full, notes)
            if self.lost:
                visited = visited & trusted
            # plan only what is open: visited aerial points drop out (ground points stay: recharge spots), so
            # a replan costs the same late in a long mission as early on
            at = {u.at for u in state.uavs.values()}
            plan_tasks = [t for t in task_list if t.is_ground or t.id not in visited or t.id in at]
            keep = {t.id for t in plan_tasks}
            base = self.base if params is self.base.params else dataclasses.replace(self.base, params=params)
            plan_inst = base.with_state(MissionState(state.time_s, frozenset(visited & keep),
                                                     state.uavs, state.ugvs), team=team, tasks=plan_tasks)
            if params.battery_reserve < self.base.params.battery_reserve:  # the whole mission keeps what it can
                full = dataclasses.replace(full, params=self.base.params.with_reserve(params.battery_reserve))
            retired = set(self.retired) | (set(self.team.uavs) - set(uavs)) | (set(self.team.ugvs) - set(ugvs))
            return Job(self.next_number(), horizon_s, plan_inst, counts, last_seq, team, task_list, joined, retired,
                       notes, com, pplan, ptl, full, measured, tuple(w.id for _, w, _ in turned.values()))

    def _turns(self, cur: Revision, counts: dict, horizon_s: float, report: dict, params, ground: list,
               skip, taken: set) -> dict:
        """UAV -> (k, waypoint, its timing) for each UAV of `report` (the fleet state for `cur`) to
        turn around in the air: flying to step k at the horizon, more than TURN_MIN_M short of that
        point (a visit; or its landing, when a ground point nearer where it will be leaves it more
        battery), at a waypoint within every UAV's reach (the plan's vehicles and the
        mission's, so the executed mission checks), and unable to fly its committed steps (`counts`)
        to their first landing, or to their end and on to a ground point, keeping the mission's
        battery reserve: the rest of the leg under way at its own rate, the later legs at `params`
        (the measured vehicles with the plan's margin). Not the larger reserve a plan keeps for the
        noise: turning a UAV around gives up its visit, which costs a sortie where it would have
        made it. The waypoint is where the report's position and velocity put it at the horizon;
        the battery there what the report's leg draws to it. Its id is none of `taken`."""
        out = {}
        inst, rules, mission_rules = cur.instance, Rules(params), rules_of(self.base)
        t_now, leg_starts = float(report.get("t", 0.0)), report.get("leg_starts") or {}
        for name, a in sorted((report.get("agents") or {}).items()):
            steps, tl = cur.plan.uavs.get(name), cur.timelines.get(name, [])
            if not steps or name in skip or not isinstance(a, dict) or a.get("mode") != "flying":
                continue
            try:
                k, c = int(a["step"]), counts.get(name, 0)
                x, y, vx, vy, battery = (float(a[f]) for f in ("x", "y", "vx", "vy", "battery_j"))
            except (KeyError, TypeError, ValueError):
                continue  # a fleet that does not say where it is going
            if not k < c <= min(len(steps), len(tl)):
                continue
            aim, ahead_s = inst.task(steps[k].point), horizon_s - t_now
            wx, wy = x + vx * ahead_s, y + vy * ahead_s
            if ahead_s < 0 or math.hypot(vx, vy) * ahead_s + TURN_MIN_M >= math.hypot(aim.x - x, aim.y - y):
                continue  # the report is past the horizon, or the UAV is (nearly) there by then
            home = min(ground, key=lambda g: math.hypot(wx - g.x, wy - g.y))
            home_m = math.hypot(wx - home.x, wy - home.y)
            if not (rules.within_reach(home_m) and mission_rules.within_reach(home_m)):
                continue
            end = next((i for i in range(k, c) if steps[i].action == RECHARGE), c - 1)
            last = inst.task(steps[end].point)
            left_j = battery - draw_ahead(inst, a, steps, end + 1, params, leg_starts.get(name))[0]
            home_j = (0.0 if steps[end].action == RECHARGE else
                      min(math.hypot(last.x - g.x, last.y - g.y) for g in ground) * params.energy_per_m)
            if left_j >= home_j + mission_rules.reserve_j:
                continue  # it can fly them: the plan goes on from there
            there_j = battery - math.hypot(wx - x, wy - y) * leg_rate(a, leg_starts.get(name), params)
            if steps[k].action == RECHARGE and (home.id == aim.id or
                                                there_j - home_m * params.energy_per_m <= left_j):
                continue  # on its last leg, and no ground point it lands at with more: it flies on
            wid = _free_id(f"{name}_waypoint_{self.next_number()}", taken | {t.id for t in inst.tasks})
            at = StepTiming(VISIT, wid, None, tl[k].depart_s, horizon_s, horizon_s, horizon_s, max(there_j, 0.0))
            out[name] = (k, Task(wid, AERIAL, wx, wy), at)
        return out

    @staticmethod
    def _within_reach(state: MissionState, params, whole: Instance, notes: list) -> MissionState:
        """`state` with every UAV's battery within what its battery holds. A UAV that cannot
        reach a ground point keeping the reserve (it is already inside it) is planned with just the
        reserve plus the flight to its nearest ground point: the one move that leaves it is to land
        there, which it can (its battery reaches it), and the rest of the team keeps the reserve."""
        uavs = {}
        ground = whole.ground_indices
        reserve_j = Rules(params).reserve_j
        for name, u in state.uavs.items():
            battery = min(u.battery_j, params.uav_battery_j)
            home_j = float(whole.flight_distances[whole.index(u.at), ground].min()) * params.energy_per_m
            if battery < home_j + reserve_j:
                where = 'inside the battery reserve' if battery >= home_j else 'short of any ground point'
                notes.append(f"{name} is {where}"
                             f" ({battery / 1000:.1f} kJ, {home_j / 1000:.1f} kJ to the nearest ground point): it "
                             "lands at the nearest ground point")
                battery = min(params.uav_battery_j, home_j + reserve_j)
            uavs[name] = UavState(u.at, u.ready_s, battery)
        return MissionState(state.time_s, state.visited, uavs, state.ugvs)

    def _lost_done(self, plan: Plan) -> dict:
        """Lost agent -> the steps of its route it has done (or started: a recharge), as the fleet
        reported them for it or for its partners: a recharge its partner reports is one it did too."""
        done = {a: self.progress.get(a, 0) for a in self.lost if a in plan.uavs or a in plan.ugvs}
        u2g, g2u = recharge_pairs(plan)
        for (a, ka), (b, kb) in list(u2g.items()) + list(g2u.items()):
            if a in done and kb < self.progress.get(b, 0):
                done[a] = max(done[a], ka + 1)
        return done

    def _whole_instance(self, tasks: list, joined: dict, team: Team) -> Instance:
        uavs = list(self.all_uavs) + [a for a in team.uavs if a not in self.all_uavs]
        ugvs = list(self.all_ugvs) + [a for a in team.ugvs if a not in self.all_ugvs]
        full_j = rules_of(self.base).full_j
        depot_node = self.base.task(self.base.depot).road_node
        state = None
        if joined:
            state = MissionState(0.0, frozenset(),
                                 {a: UavState(self.base.depot, t, full_j) for a, t in joined.items() if a in uavs},
                                 {a: UgvState(depot_node, t) for a, t in joined.items() if a in ugvs})
        # every part was validated already (tasks on submission, the state is ours): built directly, which
        # spares a validation over the whole mission on every replan
        b = self.base
        failed = tuple(a for a in uavs + ugvs if a in self.lost)
        return Instance(b.name, b.params, b.roads, list(tasks), b.depot, Team(tuple(uavs), tuple(ugvs), failed), state,
                        b.frame_id, b.geo)

    def accept(self, job: Job, plan: Plan, latency_s: float, method: str) -> Revision:
        """Make `plan` (for `job.instance`) current, or raise InputError saying why not."""
        with self.lock:
            res = simulate(job.instance, plan)
            if not res.feasible:
                raise InputError("plan", f"{method} returned an infeasible plan: {res.violations[0]}")
            cur = self.current
            if cur is None:
                whole, whole_inst = plan, job.whole or job.instance
                if job.measured:  # its times are the measured vehicles', not the model's that replays it
                    whole = dataclasses.replace(plan, mission_time_s=None)
            else:
                whole_inst = job.whole or self._whole_instance(job.tasks, job.joined, job.team)
                pre = job.prefix_plan or cur.plan
                uavs = {}
                for u in whole_inst.team.uavs:
                    uavs[u] = list(pre.uavs.get(u, []))[:job.counts.get(u, 0)] + list(plan.uavs.get(u, []))
                ugvs = {}
                for g in whole_inst.team.ugvs:
                    ugvs[g] = list(pre.ugvs.get(g, []))[:job.counts.get(g, 0)] + list(plan.ugvs.get(g, []))
                whole = Plan(whole_inst.name, uavs, ugvs, None, dict(plan.planner))
            wres = simulate(whole_inst, whole)
            broken = wres.violations
            if job.measured:
                # the model's replay of the whole mission flies the committed steps by the model, not as the
                # fleet measured them: its batteries are not the ones planned from; every other rule holds
                broken = [v for v in broken if v.rule != "battery"]
            if broken:
                raise InputError("plan", f"the whole mission with the new plan is infeasible: {broken[0]}")
            # the realistic timeline: committed prefixes as planned before, then the new plan from its state
            if cur is None:
                timelines = dict(wres.timelines)
            else:
                pre_tl = job.prefix_tl or cur.timelines
                timelines = {a: list(pre_tl.get(a, []))[:job.counts.get(a, 0)] + list(res.timelines.get(a, []))
                             for a in list(whole_inst.team.uavs) + list(whole_inst.team.ugvs)}
            mission = max([res.mission_time_s] + [tl[-1].end_s for tl in timelines.values() if tl])
            idle = []
            if cur is not None:  # an agent that sat idle and now moves again: the plan format has no wait step
                for a, steps in {**plan.uavs, **plan.ugvs}.items():
                    old = {**cur.plan.uavs, **cur.plan.ugvs}.get(a)
                    if old is None or not steps or job.counts.get(a, 0) != len(old):
                        continue
                    tl = cur.timelines.get(a, [])
                    if tl:
                        free = tl[-1].end_s
                    else:
                        start = cur.instance.uav_start(a) if a in cur.instance.team.uavs else cur.instance.ugv_start(a)
                        free = start.ready_s
                    if free < job.horizon_s - 1e-3:
                        idle.append(a)
                        job.notes.append(f"{a} was idle from {free / 60:.1f} min and resumes at "
                                         f"{job.horizon_s / 60:.1f} min (coroute.plan/1 has no wait step: a check of "
                                         "the whole mission recomputes it leaving earlier)")
            if job.commit is not None and (job.commit.converted or job.commit.released):
                moved = sorted(set(job.commit.converted) | set(job.commit.released))
                idle.extend(moved)
                job.notes.append(f"{', '.join(moved)} released from recharges on lost agents: the whole-mission "
                                 "check recomputes their timeline without the wait (coroute.plan/1 has no wait step)")
            # once an agent has waited (idle, or released from a recharge), the whole-mission recompute,
            # which has no wait step, differs from the realistic timeline in every later revision too
            waited = bool(idle) or self.waited
            # planned from what the fleet measured: a recompute by the model is not what will happen
            waited = waited or job.measured
            if not waited and abs(wres.mission_time_s - mission) > 0.1:
                raise InputError("plan", f"the new plan predicts {mission:.1f} s but the whole mission "
                                 f"recomputes to {wres.mission_time_s:.1f} s")
            whole.mission_time_s = wres.mission_time_s if not waited else None
            whole.timings = {a: [t.as_dict() for t in tl] for a, tl in timelines.items()}
            old_ids = {t.id for t in self.tasks}
            if cur is not None:
                self.superseded.append(Superseded(cur, list(self.tasks), self.team, dict(self.joined),
                                                  set(self.retired), list(self.all_uavs), list(self.all_ugvs),
                                                  self.waited, [c for c in self.pending if c.seq <= job.last_seq]))
                del self.superseded[:-HISTORY_KEEP]
            rev = Revision(job.revision, job.horizon_s, whole, whole_inst, dict(job.counts), mission,
                           timelines, latency_s, method,
                           tuple(t.id for t in job.tasks if t.id not in old_ids and t.id not in job.waypoints))
            # fold the changes in
            self.tasks = list(job.tasks)
            self.team = job.team
            for a in job.team.uavs:
                if a not in self.all_uavs:
                    self.all_uavs.append(a)
            for a in job.team.ugvs:
                if a not in self.all_ugvs:
                    self.all_ugvs.append(a)
            self.joined = dict(job.joined)
            self.retired = set(job.retired)
            self.waited = waited
            self.waypoints.update(job.waypoints)
            self.folded = [c for c in self.pending if c.seq <= job.last_seq]  # for the node's results
            self.pending = [c for c in self.pending if c.seq > job.last_seq]
            self.notes.extend(job.notes)
            del self.notes[:-NOTES_KEEP]
            if cur is not None:  # superseded: drop its cached distance tables (n x n over the whole mission)
                for key in _CACHED:
                    cur.instance.__dict__.pop(key, None)
            self.current = rev
            self.last_number = max(self.last_number, rev.number)
            self.history.append(rev)
            if len(self.history) > HISTORY_KEEP + 1:
                del self.history[1:-HISTORY_KEEP]
            if cur is not None:
                self.replans += 1
            return rev

    def flown(self, number: int):
        """The fleet is seen flying revision `number`: it never goes back to an earlier one."""
        with self.lock:
            self.superseded = [s for s in self.superseded if s.revision.number >= number]

    def superseded_revision(self, number: int) -> Revision | None:
        """Revision `number` if the current one superseded it (directly or through others) and the
        fleet may still fly it."""
        with self.lock:
            return next((s.revision for s in self.superseded if s.revision.number == number), None)

    def drop_to(self, number: int, reason: str) -> list:
        """Go back to revision `number` (see `superseded_revision`), which the fleet flies on: every
        revision after it is dropped and the changes they folded in are queued again, first, with
        their request ids. Returns the numbers dropped; the next revision is numbered above them."""
        with self.lock:
            if self.superseded_revision(number) is None:
                return []
            dropped = []
            while self.current.number != number:
                s = self.superseded.pop()
                dropped.append(self.current.number)
                if self.history and self.history[-1] is self.current:
                    self.history.pop()
                self.current = s.revision
                if not self.history or self.history[-1] is not s.revision:
                    self.history.append(s.revision)
                self.tasks, self.team, self.joined, self.retired = s.tasks, s.team, s.joined, s.retired
                self.all_uavs, self.all_ugvs, self.waited = s.all_uavs, s.all_ugvs, s.waited
                self.pending = s.folded + self.pending
            self.folded = []
            dropped.reverse()
            self.notes.append(f"revision(s) {', '.join(map(str, dropped))} dropped: {reason}; their changes are "
                              f"queued again and planned from revision {number}, which the fleet flies")
            del self.notes[:-NOTES_KEEP]
            return dropped

    def replan_failed(self, job: Job, reason: str):
        with self.lock:
            self.last_refusal = {"topic": "replan", "field": f"revision {job.revision}", "reason": reason,
                                 "time": round(time.time(), 3)}

    # ---- fleet feedback ---------------------------------------------------------------------
    def report_visit(self, point: str):
        with self.lock:
            self.reported_visited.add(point)

    def report_progress(self, agent, done: int):
        """The fleet's word that `agent` has done (or, a recharge, started) its first `done` steps."""
        with self.lock:
            self.progress[agent] = max(self.progress.get(agent, 0), int(done))

    def largest_reserve(self, params=None, waypoints: bool = False) -> float:
        """The largest battery reserve every task of the mission (queued ones too) can be served with
        (by the model's vehicles, or those of `params`); with `waypoints`, that keeps the waypoints
        within reach too (the executed mission is checked with them)."""
        return Rules(params or self.base.params).largest_reserve(self._farthest_task_m(waypoints))

    def _farthest_task_m(self, waypoints: bool = False) -> float:
        """Metres from the aerial task farthest from any ground point to its nearest one (a task to
        serve, or with `waypoints` also one where a UAV turned around in the air)."""
        with self.lock:
            tasks = self._folded()[0]  # queued removals kept: the reserve must serve them until they are folded in
            ground = [t for t in tasks.values() if t.kind == GROUND]
            return max((min(math.hypot(t.x - g.x, t.y - g.y) for g in ground)
                        for t in tasks.values() if t.kind == AERIAL and (waypoints or t.id not in self.waypoints)),
                       default=0.0)

    def set_battery_reserve(self, reserve: float) -> None:
        """Plan every later revision keeping `reserve` of the battery (InputError naming
        `battery_reserve` if it is out of range or some task could not be served with it; the mission
        is unchanged then)."""
        with self.lock:
            if reserve == self.base.params.battery_reserve:
                return
            try:
                params = self.base.params.with_reserve(reserve)
            except InputError as e:
                raise InputError("battery_reserve", e.reason) from None
            most = self.largest_reserve(waypoints=True)
            if reserve > most + 1e-9:
                raise InputError("battery_reserve", f"{reserve:g} leaves some task out of reach: the farthest "
                                 f"aerial task allows at most {most:.4f}")
            self.base = dataclasses.replace(self.base, params=params)

    def counts(self) -> dict:
        with self.lock:
            known = [t.id for t in self.tasks if t.id not in self.waypoints]
            visited = sum(1 for t in known if t in self.reported_visited)
            return {"tasks": len(known), "visited": visited, "remaining": len(known) - visited,
                    "pending_changes": len(self.pending)}

    # ---- persistence ------------------------------------------------------------------------
    def to_dict(self) -> dict:
        with self.lock:
            cur = self.current
            return {
                "schema": "coroute.mission/1",
                "base": self.base.to_dict(),
                "tasks": [t.to_dict() for t in self.tasks],
                "team": self.team.to_dict(),
                "joined": self.joined, "retired": sorted(self.retired),
                "all_uavs": self.all_uavs, "all_ugvs": self.all_ugvs,
                "reported_visited": sorted(self.reported_visited), "lost": sorted(self.lost),
                "waypoints": sorted(self.waypoints),
                "progress": dict(self.progress), "error": self.error, "replans": self.replans,
                "waited": self.waited,
                "notes": self.notes[-20:],
                "revision": None if cur is None else _revision_dict(cur),
                "last_number": self.last_number,
                "superseded": [{"revision": _revision_dict(s.revision), "tasks": [t.to_dict() for t in s.tasks],
                                "team": s.team.to_dict(), "joined": s.joined, "retired": sorted(s.retired),
                                "all_uavs": s.all_uavs, "all_ugvs": s.all_ugvs, "waited": s.waited,
                                "folded": [_change_dict(c) for c in s.folded]} for s in self.superseded],
                "pending": [_change_dict(c) for c in self.pending],
            }

    @classmethod
    def from_dict(cls, d) -> "MissionModel":
        if not isinstance(d, dict) or d.get("schema") != "coroute.mission/1":
            raise InputError("state_file", "not a coroute.mission/1 document")
        m = cls(Instance.from_dict(d["base"]))
        m.tasks = Instance.from_dict({**d["base"], "tasks": d["tasks"]}).tasks
        m.team = Team(tuple(d["team"]["uavs"]), tuple(d["team"]["ugvs"]))
        m.joined = {k: float(v) for k, v in d["joined"].items()}
        m.retired = set(d["retired"])
        m.all_uavs, m.all_ugvs = list(d["all_uavs"]), list(d["all_ugvs"])
        m.reported_visited = set(d["reported_visited"])
        m.lost = set(d.get("lost", []))
        m.waypoints = set(d.get("waypoints", []))
        m.progress = {k: int(v) for k, v in d.get("progress", d.get("recharges_started", {})).items()}
        m.error = d.get("error")
        m.waited = bool(d.get("waited", False))
        m.replans = int(d.get("replans", max(0, (d.get("revision") or {}).get("number", 1) - 1)))
        m.notes = list(d.get("notes", []))
        r = d.get("revision")
        if r is not None:
            m.current = _revision_from_dict(r)
            m.history.append(m.current)
        m.last_number = int(d.get("last_number", 0 if m.current is None else m.current.number))
        for s in d.get("superseded", []):  # their folded changes are older than the pending ones: numbered first
            tasks = Instance.from_dict({**d["base"], "tasks": s["tasks"]}).tasks
            folded = []
            for c in s["folded"]:
                m._seq += 1
                folded.append(Change(m._seq, c["kind"], m._change_message(c), time.time()))
            m.superseded.append(Superseded(_revision_from_dict(s["revision"]), tasks,
                                           Team(tuple(s["team"]["uavs"]), tuple(s["team"]["ugvs"])),
                                           {k: float(v) for k, v in s["joined"].items()}, set(s["retired"]),
                                           list(s["all_uavs"]), list(s["all_ugvs"]), bool(s["waited"]), folded))
        for c in d.get("pending", []):
            text = c["text"]
            try:
                (m.submit_tasks if c["kind"] == "tasks" else m.submit_team)(text)
            except InputError:
                pass
        return m

    def _change_message(self, c: dict):
        """The message of a saved change that was folded in already (checked then: not again)."""
        if c["kind"] == "team":
            return parse_team_message(c["text"])
        msg = parse_task_message(c["text"])
        if msg.op == "add":
            tasks = tuple(self._task_from_spec(spec, f"tasks[{i}]") for i, spec in enumerate(msg.tasks))
            msg = TaskMessage("add", tasks, request_id=msg.request_id)
        return msg


def _revision_dict(rev: Revision) -> dict:
    return {"number": rev.number, "effective_s": rev.effective_s, "committed": rev.committed,
            "instance": rev.instance.to_dict(), "plan": rev.plan.to_dict(), "method": rev.method,
            "latency_s": rev.latency_s, "mission_time_s": float(rev.mission_time_s),
            "timelines": {a: [_timing_dict(t) for t in tl] for a, tl in rev.timelines.items()}}


def _revision_from_dict(r: dict) -> Revision:
    inst = Instance.from_dict(r["instance"])
    plan = Plan.from_dict(r["plan"])
    res = simulate(inst, plan)
    if not res.feasible:
        raise InputError("state_file", f"the saved plan is infeasible: {res.violations[0]}")
    # the realistic timelines as planned (with the waits the whole-mission recompute cannot show)
    timelines = res.timelines
    if isinstance(r.get("timelines"), dict):
        timelines = {a: [StepTiming(**t) for t in tl] for a, tl in r["timelines"].items()}
    rev = Revision(r["number"], r["effective_s"], plan, inst, r["committed"],
                   float(r.get("mission_time_s", res.mission_time_s)), timelines, r.get("latency_s", 0.0),
                   r.get("method", ""))
    plan.timings = {a: [t.as_dict() for t in tl] for a, tl in timelines.items()}
    return rev


def _timing_dict(t: StepTiming) -> dict:
    d = {}
    for k in ("action", "point", "partner", "depart_s", "arrive_s", "start_s", "end_s", "battery_j", "road_path"):
        v = getattr(t, k)
        if k == "road_path" and v is not None:
            v = [int(n) for n in v]
        elif k.endswith("_s") or k == "battery_j":
            v = None if v is None else float(v)
        d[k] = v
    return d


def _change_dict(c: Change) -> dict:
    import json
    rid = {"request_id": c.msg.request_id} if c.msg.request_id else {}
    if c.kind == "tasks":
        if c.msg.op == "add":
            text = json.dumps({"op": "add", "tasks": [t.to_dict() for t in c.msg.tasks], **rid})
        else:
            text = json.dumps({"op": "remove", "ids": list(c.msg.ids), **rid})
    else:
        text = json.dumps({"op": c.msg.op, "uavs": list(c.msg.uavs), "ugvs": list(c.msg.ugvs), **rid})
    return {"kind": c.kind, "text": text}


def _free_id(wanted: str, used: set) -> str:
    """`wanted`, or with a suffix where it is one of `used`."""
    out, n = wanted, 1
    while out in used:
        n += 1
        out = f"{wanted}_{n}"
    return out


def _named(msg, request_id):
    return msg if msg.request_id or not request_id else dataclasses.replace(msg, request_id=request_id)


def _started(report: dict | None) -> dict:
    """agent -> the steps `report` (a fleet state for the current revision) shows it has done or is
    doing: a UAV flying its step k or an agent recharging at it has started it, whatever the plan's
    times say (the fleet ahead of them would refuse a revision that changes it)."""
    out = {}
    for name, a in ((report or {}).get("agents") or {}).items():
        if isinstance(a, dict) and isinstance(a.get("step"), int):
            flying = a.get("kind") == "uav" and a.get("mode") == "flying"
            out[name] = a["step"] + (1 if flying or a.get("mode") == "recharging" else 0)
    return out


def _apply_team(msg: TeamMessage, uavs: list, ugvs: list):
    if msg.op == "set":
        return list(msg.uavs), list(msg.ugvs)
    if msg.op == "add":
        return uavs + [u for u in msg.uavs if u not in uavs], ugvs + [g for g in msg.ugvs if g not in ugvs]
    return [u for u in uavs if u not in msg.uavs], [g for g in ugvs if g not in msg.ugvs]


def _same_task(a: Task, b: Task) -> bool:
    if a.kind != b.kind:
        return False
    if a.kind == GROUND:
        return a.road_node == b.road_node
    return math.hypot(a.x - b.x, a.y - b.y) <= 1e-3


def _where(t: Task) -> str:
    return f"road node {t.road_node}" if t.kind == GROUND else f"x {t.x:.1f}, y {t.y:.1f}"
