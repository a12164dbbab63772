"""What the planner node decides, with no ROS in it: the link with the fleet, lost agents, replans
and the mission's end (docs/ROS.md).

`MissionCoordinator` takes what arrives (task and team messages, fleet events, fleet state, the
periodic tick) and returns what to send as an `Outbox`; the planner node (ros/planner_node.py)
turns outboxes into messages, an in-process harness (bench/in_process.py) reads them directly. A replan
is a `ReplanJob` in an outbox, planned by `run_job`: on the node's worker thread, or inline.

No threads here. Wall time comes from `clock` (monotonic seconds) or a `now` argument, so a test
drives lost-agent detection and the fleet's speed deterministically. The node calls in from two
threads (its executor and its planning worker): saving holds the model's lock and building a sync
message holds one of its own, so an earlier state never overwrites a later one on the disk, nor
(the node skips a sync older than the last it sent) on the fleet's side.
"""
from __future__ import annotations

import json
import math
import os
import threading
import time
import types
from dataclasses import dataclass, field

from ..methods import registry
from ..planners.contract import fallback_plan
from ..planners.defaults import FALLBACK_METHOD, node_defaults
from ..problem.errors import InputError
from ..problem.rules import rules_of
from .simulated_fleet import HOLD_EPS_S, keeps_history
from .link import EventInbox, new_run_id, sync_message
from .measured import WorldEstimate
from .messages import MessageError, request_id_of
from .model import MissionModel, Revision
from .watch import forecast

DEFAULTS = node_defaults()
LATENCIES_KEEP = 100
BOOKKEEPING_SHARE = 0.1  # of replan_time_budget kept for the whole-mission check and the state file
FLEET_CLOCK_WINDOW_S = 5.0  # wall seconds of fleet-state samples the fleet's speed is measured over
HOLD_WAIT_S = 1.0  # wall seconds a finished replan waits for the fleet state to show the hold
HOLD_POLL_S = 0.02
HOLD_LEAD_S = 1.5  # wall seconds at least between the fleet and the hold of a replan started on our own
ALARM_STEP = 0.02  # the watch replans again for the same landing once its forecast is this share of the battery worse
WORLD_MOVED = 0.03  # a measured energy per metre this far from the plan's replans at the next recharge event


@dataclass
class PlannerSettings:
    """The planner node's parameters that change how it plans and watches the fleet (same names)."""

    method: str = DEFAULTS["method"]
    samples: int = DEFAULTS["samples"]
    replan_time_budget: float = DEFAULTS["replan_time_budget"]
    model: str = ""  # model file for the drl methods; empty: the shipped one
    lost_timeout: float = 0.0  # wall seconds of silence before an agent is marked lost (0: off)
    battery_reserve: float = DEFAULTS["battery_reserve"]  # share of the battery every landing keeps
    watch: bool = True  # replan between recharge events when a landing is predicted low or late
    reserve_alarm: float = DEFAULTS["reserve_alarm"]  # ... low: a predicted landing battery under this share
    max_delay_s: float = DEFAULTS["max_delay_s"]  # ... late: a predicted landing this much behind the plan
    learn_world: bool = True  # plan from the fleet's report and the measured vehicles, not the plan's prediction
    energy_margin: float = DEFAULTS["energy_margin"]  # plans draw this much more per metre than measured


@dataclass(frozen=True)
class ReplanJob:
    kind: str  # "initial": the first plan, from the depot; "replan": fold the queued changes in at horizon_s
    horizon_s: float
    reason: str | None = None


@dataclass
class PlanRelease:
    """A revision to publish: its plan message, each agent's path, the markers."""

    revision: Revision
    active_team: dict
    visited: set  # task points the markers show as visited

    def message(self) -> dict:
        """The /coroute/plan message (docs/ROS.md)."""
        rev = self.revision
        return {"revision": rev.number, "effective_s": rev.effective_s, "committed": rev.committed,
                "mission_time_s": rev.mission_time_s, "method": rev.method, "latency_s": rev.latency_s,
                "new_tasks": list(rev.new_tasks), "active_team": self.active_team,
                "instance": rev.instance.to_dict(), "plan": rev.plan.to_dict()}


@dataclass
class MarkerRefresh:
    """The current revision's markers again, with more task points visited."""

    revision: Revision
    visited: set
    t_s: float


@dataclass
class Outbox:
    """What one call decided. The node sends it in this order: logs, plans (each with its markers),
    marker refreshes, syncs, results, status; then it queues the jobs."""

    logs: list = field(default_factory=list)  # (level, text); level: debug | info | warning | error
    plans: list = field(default_factory=list)  # PlanRelease
    markers: list = field(default_factory=list)  # MarkerRefresh
    syncs: list = field(default_factory=list)  # sync messages (docs/ROS.md, The link), seq ascending
    results: list = field(default_factory=list)  # request results (docs/ROS.md, Results)
    status: bool = False  # the status changed: send `status()` and its diagnostics
    jobs: list = field(default_factory=list)  # ReplanJob, for `run_job`

    def log(self, level: str, text: str):
        self.logs.append((level, text))

    def extend(self, other: "Outbox") -> "Outbox":
        for name in ("logs", "plans", "markers", "syncs", "results", "jobs"):
            getattr(self, name).extend(getattr(other, name))
        self.status = self.status or other.status
        return self


class MissionCoordinator:
    def __init__(self, model: MissionModel, settings: PlannerSettings | None = None, *, frame_id: str | None = None,
                 link: dict | None = None, persist=None, clock=time.monotonic, epoch=time.time, sleep=time.sleep):
        """`persist(state)`: writes `to_dict()`'s state (None: nothing is saved); `clock`: monotonic wall
        seconds (lost agents, the fleet's speed); `epoch`: Unix time for the "time" of results;
        `sleep`: how a finished replan waits for the fleet state to show the hold."""
        self.model = model
        self.settings = settings or PlannerSettings()
        self.frame_id = model.base.frame_id if frame_id is None else frame_id
        self.clock, self.epoch, self.sleep = clock, epoch, sleep
        self.hold_wait_s = HOLD_WAIT_S
        self._persist = persist
        self._sync_lock = threading.Lock()
        # the link to the fleet (docs/ROS.md, The link): events processed, and what the latched sync says
        self.inbox = EventInbox()
        self.sync_seq = 0
        self.answer = None  # to the last event the fleet waits on
        # {"t", "revision", "reason"} of the last replan the fleet was asked to hold for; it stays in the sync
        # after that revision is out (a fleet that has not got the plan yet keeps holding), None once refused
        self.hold = None
        self.verdict = None  # {"complete", "reason"} once the mission is over
        if link:
            self.inbox = EventInbox.from_dict(link.get("inbox"))
            self.sync_seq = int(link.get("sync_seq", 0))
            self.answer, self.hold, self.verdict = link.get("answer"), link.get("hold"), link.get("verdict")
        self.run_id = new_run_id()  # names this planner in the sync and the request ids it assigns
        self.stopped = False  # set by `stop()`: a replan under way is given up
        self.sim_t = 0.0  # mission time, as the fleet last said it
        self.fleet_state = {}  # the last fleet state message
        self.agent_states = {}  # agent -> its last reported entry of a fleet state message, with that message's "t"
        self.latencies = []
        self.method_in_use = None
        self.fallback_reason = None
        self.planning = False
        self.complete = False
        self.last_accepted = None
        self.last_error = None
        self.horizon_s = None  # horizon of the replan under way
        self._acks_due = False
        self._requests = 0  # request ids assigned to messages that carry none
        self._waiting_said = None  # revision at which we said the mission is stalled, not over
        self._markers_visited = -1
        self._failed_at = None  # horizon of the last replan that failed (no retry there at the end)
        self._last_seen = {}  # agent -> wall time it was last in a fleet state
        self._fleet_clock = []  # (wall, mission time) samples from fleet states: the fleet's speed
        self._steps = {}  # agent -> last step index the fleet reported
        self._fleet_seen = None  # wall time of the last fleet state
        self._lost_replan_rev = None  # revision at which we last replanned on our own for lost agents
        self._refusal = None  # (refused, flown) revision numbers of a refusal heard while a replan ran
        self._replan_due = None  # (reason, wall time): replan at once, from a fleet state fresher than that
        self.estimate = WorldEstimate()  # the vehicles as the fleet's reports show them
        self.forecasts = []  # the watch's latest landing forecasts
        self._watched_rev = None  # revision the watch last replanned (once a revision)
        self._planned_draw = None  # joules per metre of usable battery the current revision was planned with
        self.leg_starts = {}  # UAV -> [x, y, battery] where it began its leg under way (its last point)
        self._alarmed = {}  # UAV -> the landing battery forecast the watch last replanned for (until it lands)
        if model.current is None:  # a new mission: flown with the reserve (a resumed one has its own)
            self._fly_with_reserve(self.settings.battery_reserve)

    def _fly_with_reserve(self, reserve: float):
        """The mission keeps `reserve`, or the largest reserve its tasks allow (and says so)."""
        most = self.model.largest_reserve()
        if reserve > most:
            self.model.notes.append(f"battery_reserve {reserve:g} would leave a task out of reach: this mission "
                                    f"keeps {most:.4f} (its farthest aerial task)")
            reserve = most
        self.model.set_battery_reserve(reserve)

    def set_battery_reserve(self, reserve: float):
        """A live change: every later revision keeps `reserve`; InputError (field battery_reserve)
        if it is out of range or leaves a task out of reach, and nothing changes."""
        self.model.set_battery_reserve(reserve)
        self.settings.battery_reserve = reserve

    @classmethod
    def from_dict(cls, d: dict, settings: PlannerSettings | None = None, **options) -> "MissionCoordinator":
        """A coordinator resumed from `to_dict()`'s state; InputError, ValueError, KeyError or TypeError
        if it is not one."""
        return cls(MissionModel.from_dict(d), settings, link=d.get("link") or {}, **options)

    def to_dict(self) -> dict:
        """The whole state to persist: the mission model's, and the link's under "link"."""
        return {**self.model.to_dict(), "link": {"inbox": self.inbox.to_dict(), "sync_seq": self.sync_seq,
                                                 "answer": self.answer, "hold": self.hold, "verdict": self.verdict}}

    def save(self):
        if self._persist is None:
            return
        # built and written under the model's lock: a later state is never overwritten by an earlier one, and
        # a replan that saves its revision under that lock takes no second lock in the other order
        with self.model.lock:
            self._persist(self.to_dict())

    def stop(self):
        self.stopped = True

    # ---- start -----------------------------------------------------------------------------------
    def start(self) -> Outbox:
        """The first plan to make, or a resumed mission's revision to publish again."""
        out = Outbox()
        m = self.model
        if m.current is None:
            self.planning = True
            out.jobs.append(ReplanJob("initial", 0.0))
        else:
            self.latencies = [round(r.latency_s, 4) for r in m.history]
            self.complete = bool(self.verdict and self.verdict.get("complete"))
            out.plans.append(self._release_of(m.current))
            if self.hold is not None and self.hold["revision"] > m.current.number:
                # the replan died with the old process: give it up at once rather than hold the fleet while the
                # policy loads again (seconds under load); the changes stay queued for the next recharge event
                out.log("warning", f"the replan for revision {self.hold['revision']} died with the old process: "
                                   "releasing the fleet; its changes wait for the next recharge event")
                self.hold = None
                self.save()
        # latched: a fleet that holds for a replan that died with the old process is released
        out.syncs.append(self._sync())
        out.status = True
        return out

    def warm_up(self) -> Outbox:
        """Load the method's policy before any event needs a replan: a restarted planner that loaded
        it only on its first replan took seconds more, and a fleet that could not wait that long
        passed the horizon (the replan was dropped)."""
        out = Outbox()
        model = self.settings.model
        try:
            registry.warm_up(self.settings.method, **({"model": model} if model else {}))
        except Exception as e:  # the first replan reports it (and falls back)
            out.log("debug", f"warm-up: {type(e).__name__}: {e}")
        return out

    # ---- task and team messages (validate and queue only) ---------------------------------------
    def submit_tasks(self, text: str, topic: str = "tasks") -> Outbox:
        """A task message: its result is `results[0]` of the outbox."""
        out = Outbox()
        self._submit(topic, self.model.submit_tasks, text, out)
        return out

    def submit_team(self, text: str, topic: str = "team") -> Outbox:
        """A team message: its result is `results[0]` of the outbox."""
        out = Outbox()
        self._submit(topic, self.model.submit_team, text, out)
        return out

    def submit_tasks_at(self, topic: str, frame_id: str, points, prefix: str) -> Outbox:
        """One aerial task at each (x, y) of `points` in `frame_id` (RViz clicks, a PoseArray)."""
        out = Outbox()
        if frame_id != self.frame_id:
            self._result({"request_id": self._new_request_id(), "topic": topic, "status": "refused",
                          "field": "header.frame_id", "reason": f"must be the planner's frame {self.frame_id!r} "
                          f"(no transform is looked up), got {frame_id!r}"}, out)
            return out
        # ids from the position (to the cm): the same click twice changes nothing
        tasks = [{"id": f"{prefix}_{x:.2f}_{y:.2f}", "kind": "aerial", "x": x, "y": y} for x, y in points]
        self._submit(topic, self.model.submit_tasks, json.dumps({"op": "add", "tasks": tasks}), out)
        return out

    def _new_request_id(self) -> str:
        self._requests += 1
        return f"{self.run_id}-{self._requests}"

    def _submit(self, topic, fn, text, out: Outbox):
        rid = request_id_of(text) or self._new_request_id()
        result = {"request_id": rid, "topic": topic}
        try:
            done = fn(text, request_id=rid)
            self.last_accepted = {"topic": topic, **done, "time": round(self.epoch(), 3)}
            result.update(status="queued" if done["queued"] else "unchanged", **done)
            out.log("info", f"{topic}: queued {done['queued']}, unchanged {done['unchanged']}")
            self.save()
        except InputError as e:
            if not isinstance(e, MessageError):
                self.model.refuse(topic, e.field, e.reason)
            result.update(status="refused", field=e.field, reason=e.reason)
            out.log("warning", f"refused {topic} message: {e}")
        except Exception as e:  # never let a message kill the planner
            self.model.refuse(topic, "message", f"internal error: {type(e).__name__}: {e}")
            result.update(status="refused", field="message", reason=f"internal error: {type(e).__name__}: {e}")
            out.log("error", f"error handling {topic} message: {e!r}")
        self._result(result, out)
        out.status = True

    def _result(self, result: dict, out: Outbox):
        out.results.append({**result, "time": round(self.epoch(), 3)})

    # ---- the fleet's state -----------------------------------------------------------------------
    def on_fleet_state(self, state, now: float | None = None) -> Outbox:
        """A fleet state message (a dict, or its JSON): mission time, each reported agent's entry
        (kind, x, y, mode, step, steps, battery_j), hold, stalled. Unreadable ones are ignored. The
        watch looks at every readable one (its replan comes in the outbox)."""
        now = self.clock() if now is None else now
        out = Outbox()
        try:
            d = json.loads(state) if isinstance(state, (str, bytes)) else state
            self.sim_t = float(d.get("t", self.sim_t))
            self.fleet_state = d
            self._fleet_flies(d.get("revision"), out, d)  # first: a dropped revision's steps are read as the fleet's
            timeout = float(self.settings.lost_timeout)
            if self._fleet_seen is None or now - self._fleet_seen > 0.5 * timeout:
                for name in self._last_seen:  # no fleet yet, or the link to it was down: nobody could report
                    self._last_seen[name] = now
            self._fleet_seen = now
            self._fleet_clock = [c for c in self._fleet_clock if now - c[0] < FLEET_CLOCK_WINDOW_S] + [(now,
                                                                                                        self.sim_t)]
            cur = self.model.current
            for name, a in d.get("agents", {}).items():
                self._last_seen[name] = now
                self.agent_states[name] = {**a, "t": self.sim_t}
                self._progress(cur, name, a, d.get("revision"))
        except (ValueError, TypeError, AttributeError, KeyError):
            return Outbox()
        self._watch(out)  # at the fleet's own rate: a leg lasts minutes, a status period may be more at speed
        return out

    def _progress(self, cur, name, a, revision):
        """What the fleet says an agent has done (steps before `step` of its route): visits and a UGV's
        recharges heard again, e.g. after a restart that missed their events."""
        k = int(a.get("step", 0))
        if cur is None or revision != cur.number or self._steps.get(name) == k:
            return
        self._steps[name] = k
        steps = {**cur.plan.uavs, **cur.plan.ugvs}.get(name, [])
        for s in steps[:k]:
            self.model.report_visit(s.point)
        self.model.report_progress(name, k + (1 if a.get("mode") == "recharging" else 0))

    def fleet_speed(self) -> float | None:
        """Mission seconds per wall second, as the fleet state shows it (None until measured)."""
        if len(self._fleet_clock) < 2 or self._fleet_clock[-1][0] - self._fleet_clock[0][0] < 0.2:
            return None
        (w0, t0), (w1, t1) = self._fleet_clock[0], self._fleet_clock[-1]
        return max(0.0, (t1 - t0) / (w1 - w0))

    # ---- the periodic tick -----------------------------------------------------------------------
    def tick(self, now: float | None = None) -> Outbox:
        """Every status period: lost agents, a fleet that can move no more, the status, the markers."""
        now = self.clock() if now is None else now
        out = Outbox()
        if self._refusal is not None and not self.planning:
            self._take_refusal(*self._refusal, out)
        self._check_lost(now, out)
        if self._replan_due is not None and not self.model.has_pending():
            self._replan_due = None  # nothing to fold in (a dropped watch replan: the watch looks again)
        if self._replan_due is not None and self._fleet_seen is not None and self._fleet_seen >= self._replan_due[1]:
            self._replan_now(self._replan_due[0], out)  # waits for the fleet's speed, seen since the drop
        fs = self.fleet_state or {}
        if (self.verdict is None and fs.get("stalled") and fs.get("revision") == self._current_number()
                and not self.planning):
            if self.model.has_pending():
                # nothing moves any more and no event will come to fold the queued changes in (e.g. every
                # route ended while a replan ran, and that replan was dropped): replan now
                self._replan_now("the fleet has run its routes with changes queued", out)
            else:
                self._decide_end(out)  # nothing moves any more (e.g. the rest waits for the last UAV, which failed)
                if self.verdict is not None:
                    self.save()
                    out.syncs.append(self._sync())
        out.status = True
        cur = self.model.current
        n = len(self.model.reported_visited)
        if cur is not None and n != self._markers_visited and not self.planning:
            self._markers_visited = n  # fade visited points
            out.markers.append(MarkerRefresh(cur, set(self.model.reported_visited), self.sim_t))
        return out

    def _check_lost(self, now: float, out: Outbox):
        timeout = float(self.settings.lost_timeout)
        if timeout <= 0 or not self.fleet_state or self.complete:
            return
        if self._fleet_seen is None or now - self._fleet_seen > 0.5 * timeout:
            return  # no fleet state at all: the link (or the fleet process) is down, not the agents
        cur = self.model.current
        if self.model.lost and self.model.has_pending() and cur is not None and self._lost_replan_rev != cur.number:
            self._replan_now("lost agents to plan around", out)  # e.g. resumed after a restart
        for name in list(self.model.team.uavs) + list(self.model.team.ugvs):
            seen = self._last_seen.setdefault(name, now)
            if now - seen > timeout and name not in self.model.lost:
                if self.model.mark_lost(name, f"silent for {now - seen:.1f} s"):
                    out.log("warning", f"{name} silent for {now - seen:.1f} s: marked lost, its tasks are "
                                       "reassigned now")
                    self.save()
                    self._replan_now(f"{name} lost", out)
                else:
                    self.save()
                    if self.model.error:
                        out.log("error", self.model.error)

    def measured_params(self):
        """The vehicles as measured (the model's until the fleet has reported legs)."""
        params = self.model.base.params
        return self.estimate.planning_params(params) if self.settings.learn_world else params

    def _report(self) -> dict | None:
        """The fleet's latest state when it is for the current revision (what a replan starts from),
        with where each UAV began its leg under way."""
        cur, fs = self.model.current, self.fleet_state
        if cur is None or not fs or fs.get("revision") != cur.number:
            return None
        return {**fs, "leg_starts": dict(self.leg_starts)}

    def _watch(self, out: Outbox):
        """Replan now when a UAV is predicted to land under the alarm level or later than max_delay_s."""
        s, cur, report = self.settings, self.model.current, self._report()
        if not s.watch or report is None or self.planning or self.complete or self._watched_rev == cur.number:
            return
        self.forecasts = forecast(cur.instance, cur.plan, cur.timelines, report, self.measured_params(),
                                  cur.committed, self.leg_starts)
        full = self.model.base.params.uav_battery_j
        for f in self.forecasts:
            why = None
            last = self._alarmed.get(f.uav)
            if last is not None and f.battery_j > last - ALARM_STEP * full:
                continue  # replanned for this landing already, and it looks no worse: a replan would change nothing
            if f.battery_j < s.reserve_alarm * full:
                why = f"{f.uav} is predicted to land at {f.point} with {f.battery_j / full:.1%} of its battery"
            elif f.late_s > s.max_delay_s:
                why = f"{f.uav} is predicted to land at {f.point} {f.late_s:.0f} s late"
            if why:
                jobs = len(out.jobs)
                self._replan_now(why, out, force=True)
                if len(out.jobs) > jobs:  # (not before the fleet's speed is known: the hold needs it)
                    out.log("warning", f"{why}: replanning now")
                    self._watched_rev = cur.number
                    self._alarmed[f.uav] = f.battery_j
                return

    def _replan_now(self, reason: str, out: Outbox, force: bool = False):
        """Replan without waiting for a recharge event (an agent was lost: UAVs may be waiting on it;
        with `force`, also with nothing queued: the watch saw a landing in danger): at a horizon a
        little ahead of the fleet, which is asked to hold there."""
        cur = self.model.current
        if cur is None or self.planning or self.complete or not (force or self.model.has_pending()):
            return
        fs = self.fleet_state or {}
        if self._fleet_behind(fs.get("revision"), fs.get("t")):
            return  # a replan on a revision the fleet may never take: once it takes it, or that one is dropped
        speed = self.fleet_speed()
        if speed is None:
            return  # e.g. just restarted: without the fleet's speed the hold could land in its past; next period
        # far enough ahead that the replan is in before the fleet gets there (it takes its budget at most): a fleet
        # with a short hold_timeout that had to wait for it would give up and fly past
        hold = self.sim_t + max(60.0, max(HOLD_LEAD_S, float(self.settings.replan_time_budget)) * speed)
        self._lost_replan_rev = cur.number
        self._start_replan(hold, reason, out)
        out.status = True

    def _start_replan(self, horizon_s: float, reason: str, out: Outbox):
        """Ask the fleet to hold at `horizon_s` for the next revision, and plan it. The hold is saved
        before it is sent, so a planner restarted from its state knows to release the fleet."""
        self.planning = True
        self.horizon_s = horizon_s
        self._replan_due = None
        self.hold = {"t": horizon_s, "revision": self._next_rev(), "reason": reason}
        self.save()
        out.syncs.append(self._sync())
        out.jobs.append(ReplanJob("replan", horizon_s, reason))

    # ---- the fleet's events --------------------------------------------------------------------
    def on_event(self, event) -> Outbox:
        """A fleet event (a dict, or its JSON): counted once, in order, acknowledged by `flush_acks`;
        one the fleet waits on (recharge_start, routes_done) is answered in the sync."""
        out = Outbox()
        try:
            ev = json.loads(event) if isinstance(event, (str, bytes)) else event
            if not isinstance(ev, dict) or not self.inbox.accept(ev):
                return out  # a repeat, or out of order: the fleet sends every event again until we ack it
            self._acks_due = True
            etype = ev["type"]
            self.sim_t = max(self.sim_t, float(ev.get("t", 0.0)))
            if etype in ("visit", "recharge_start"):
                if not isinstance(ev.get("point"), str) or not isinstance(ev.get("agent"), str):
                    raise TypeError("point and agent must be strings")
            if etype == "recharge_start" and not isinstance(ev.get("ugv"), str):
                raise TypeError("ugv must be a string")
        except (ValueError, KeyError, TypeError, AttributeError):
            out.log("warning", "unreadable fleet event")
            return out
        try:
            self._handle_event(ev, etype, out)
        except Exception as e:  # a strange event must not kill the planner
            out.log("error", f"error handling fleet event {etype!r}: {type(e).__name__}: {e}")
        return out

    def report_event(self, ev: dict):
        """What a fleet event says was done, into the model: the point visited (a recharge's too) and
        each agent's steps done. Neither counted in the link nor answered."""
        etype = ev.get("type")
        if self.settings.learn_world:
            self.estimate.observe_event(ev)
        self._note_leg_start(ev)
        if etype == "visit" or etype == "recharge_start":
            self.model.report_visit(ev.get("point"))
        # the steps before the event's step are done; a recharge that starts is under way, so it counts too
        # (a UAV that has only landed for it has not started it: its UGV may never come)
        under_way = 1 if etype == "recharge_start" else 0
        for who, key in (("agent", "step"), ("ugv", "ugv_step")):
            if isinstance(ev.get(key), int) and isinstance(ev.get(who), str):
                self.model.report_progress(ev[who], ev[key] + under_way)

    def _note_leg_start(self, ev: dict):
        """A UAV that visited a point or ended a recharge starts its next leg there, with that battery."""
        cur, agent = self.model.current, ev.get("agent")
        if ev.get("type") not in ("visit", "recharge_end") or cur is None or "battery_j" not in ev:
            return
        if ev.get("type") == "recharge_end":
            self._alarmed.pop(agent, None)  # landed: the next landing is a new one
        if cur.instance.has_task(ev.get("point")):
            t = cur.instance.task(ev["point"])
            self.leg_starts[agent] = [t.x, t.y, float(ev["battery_j"])]

    def _handle_event(self, ev: dict, etype: str, out: Outbox):
        self.report_event(ev)
        self._fleet_flies(ev.get("revision"), out)
        if etype == "violation":
            out.log("error", f"fleet reports a broken rule: {ev.get('agent')}: {ev.get('rule')}: {ev.get('message')}")
            if ev.get("rule") == "plan_rewrites_history":
                self._refused(ev, out)
        if etype == "hold_broken":
            hold = ev.get("hold") if isinstance(ev.get("hold"), dict) else {}
            t = hold.get("t") if isinstance(hold.get("t"), (int, float)) else ev["t"]
            said = (f"the fleet gave up holding at {t / 60:.1f} min for revision {hold.get('revision')} (its "
                    f"hold_timeout) and flies revision {ev.get('revision')} on")
            out.log("warning", said)
            self.model.notes.append(said)
        if etype == "battery_depleted" and isinstance(ev.get("agent"), str):
            name = ev["agent"]
            if self.model.mark_lost(name, f"down at ({ev.get('x', 0.0):.0f}, {ev.get('y', 0.0):.0f}): its battery "
                                          "ran empty"):
                out.log("error", f"{name} is down: its battery ran empty; its tasks are reassigned now")
                self.save()
                self._replan_now(f"{name} down", out)
            elif self.model.error:
                out.log("error", self.model.error)
        if etype in ("recharge_start", "routes_done") and not ev.get("late"):
            self._answer(ev, out)  # a late event (a silent agent's, heard again) waits for no answer: it is past

    def _answer(self, ev: dict, out: Outbox):
        """Answer an event the fleet waits on: hold for a replan (changes are queued), or carry on;
        at `routes_done` also the verdict: complete only if every task has been reported visited."""
        cur = self.model.current
        hold = None
        gave_up = ev["type"] == "routes_done" and self._failed_at is not None and abs(self._failed_at - ev["t"]) < 1e-6
        behind = self._fleet_behind(ev.get("revision"), ev["t"])  # a replan would build on a revision it may not take
        if (cur is not None and not self.planning and not gave_up and not behind
                and (self.model.has_pending() or self._world_moved())):
            if ev["type"] == "recharge_start":
                # the fleet times the recharge through the kernel; without end_s, the longest one can last
                hold = float(ev.get("end_s", ev["t"] + rules_of(self.model.base).longest_recharge_s))
            else:
                hold = float(ev["t"])
        self.answer = {"event": ev.get("seq"), "hold_s": hold, "revision": None if hold is None else self._next_rev()}
        if ev["type"] == "routes_done" and hold is None and not self.planning:
            self._decide_end(out)
        if hold is not None:
            self._start_replan(hold, f"{ev['type']} of {ev.get('agent')} at {ev['t'] / 60:.1f} min", out)
        else:
            self.save()
            out.syncs.append(self._sync())
        out.status = True

    # ---- a revision the fleet cannot take ---------------------------------------------------------
    def _fleet_behind(self, revision, t) -> bool:
        """The fleet, at mission time `t` on `revision`, is past the current revision's horizon without
        it, and the current revision superseded the one it flies: it may never take the current one."""
        cur = self.model.current
        return (cur is not None and isinstance(revision, int) and revision < cur.number
                and isinstance(t, (int, float)) and t > cur.effective_s + 1e-3
                and self.model.superseded_revision(revision) is not None)

    def _fleet_flies(self, revision, out: Outbox, state: dict | None = None):
        """The fleet says it flies `revision` (an event's or a fleet state's): the revisions before it
        are not needed any more. With `state` (a fleet state), a newer current revision is dropped
        when some agent has done or started a step it changes: the fleet can never take it."""
        if not isinstance(revision, int) or isinstance(revision, bool):
            return
        m = self.model
        m.flown(revision)
        cur, flown = m.current, m.superseded_revision(revision)
        if state is None or flown is None or self.planning:
            return
        routes, new = {**flown.plan.uavs, **flown.plan.ugvs}, {**cur.plan.uavs, **cur.plan.ugvs}
        for name, a in (state.get("agents") or {}).items():
            if (name not in routes or name not in new or name in cur.instance.team.failed
                    or not {"step", "mode"} <= set(a)):
                continue
            kind = "uav" if name in flown.plan.uavs else "ugv"
            # a UAV turned around in the air is at its waypoint at the horizon: not once the fleet is past it
            before = float(state.get("t", 0.0)) <= cur.effective_s + HOLD_EPS_S
            if not keeps_history(kind, str(a.get("mode")), int(a.get("step", 0)), routes[name], new[name],
                                 lambda _, before=before: before):
                self._drop_to(revision, f"{name} flew on with revision {revision} past revision {cur.number}'s "
                                        f"horizon ({cur.effective_s / 60:.1f} min): it is at step {a.get('step')} "
                                        f"({a.get('mode')}), which revision {cur.number} changes", out)
                return

    def _refused(self, ev: dict, out: Outbox):
        """The fleet refused a revision that rewrites steps it has done: its violation names the revision
        refused and the one it flies on (a fleet that names neither: the current one, and the one its
        state shows)."""
        cur = self.model.current
        if cur is None:
            return
        refused = ev.get("refused", cur.number)
        flown = ev.get("revision", (self.fleet_state or {}).get("revision"))
        if self.planning:
            self._refusal = (refused, flown)  # the replan under way reads the model: taken at the next tick
        else:
            self._take_refusal(refused, flown, out)

    def _take_refusal(self, refused, flown, out: Outbox):
        self._refusal = None
        cur = self.model.current
        if (cur is None or refused != cur.number or not isinstance(flown, int)
                or self.model.superseded_revision(flown) is None):
            return  # an older revision's refusal, or one flown on from a revision we no longer have
        self._drop_to(flown, f"the fleet refused revision {refused} (it rewrites steps flown meanwhile)", out)

    def _drop_to(self, revision: int, why: str, out: Outbox):
        """Go back to the revision the fleet flies and replan from it, as it flies it: at once, a little
        ahead of the fleet (once its speed is seen again), or at its next recharge event."""
        dropped = self.model.drop_to(revision, why)
        if not dropped:
            return
        out.log("warning", f"dropped revision(s) {', '.join(map(str, dropped))}: {why}; their changes are queued "
                           f"again and replanned from revision {revision}, which the fleet flies")
        self.hold = None  # the fleet is not to wait for a dropped revision
        self._planned_draw = None  # (the dropped revision's)
        self._steps = {}  # steps the fleet reported are read again against the revision it flies
        self._lost_replan_rev = self._watched_rev = None
        self._replan_due = (f"revision {dropped[-1]} dropped: the fleet flies revision {revision}", self.clock())
        self.save()
        out.syncs.append(self._sync())
        out.markers.append(MarkerRefresh(self.model.current, set(self.model.reported_visited), self.sim_t))
        out.status = True

    def _world_moved(self) -> bool:
        """The vehicles as measured now draw more than WORLD_MOVED above or below what the current
        revision was planned for (with its margin): a replan at this recharge event plans the rest of
        the mission for them. Above, the plan no longer holds; below, it flies with more battery
        left than it needs (the first plan's margin, before the noise was measured) and is slower
        than the world allows."""
        if not self.settings.learn_world or self._planned_draw is None:
            return False
        self._plan_settings()
        now = _draw(self.model.planning_params(self.estimate))
        return abs(now / self._planned_draw - 1.0) > WORLD_MOVED

    def _plan_settings(self):
        """The settings the mission model plans with: the margin, and the reserve the noise needs."""
        self.model.energy_margin = float(self.settings.energy_margin)
        self.model.reserve_from_noise = bool(self.settings.learn_world)

    def _decide_end(self, out: Outbox):
        """The fleet has run every route and nothing is queued: the mission is complete if every task
        was reported visited; failed if the remaining team cannot finish (status error); else not
        over (e.g. a silent agent not yet marked lost: its work is planned again once it is)."""
        remaining = self.model.counts()["remaining"]
        error = self.model.error or (self.last_error if self.model.lost else None)
        if remaining == 0:
            self.verdict = {"complete": True, "reason": None}
            self.complete = True
        elif error:
            self.verdict = {"complete": False, "reason": f"{remaining} task(s) unvisited: {error}"}
        elif self._waiting_said != self._current_number():
            self._waiting_said = self._current_number()
            out.log("warning", f"nothing moves any more but {remaining} task(s) are not reported visited; "
                               "waiting for the fleet (lost agents are planned around after lost_timeout)")

    def flush_acks(self) -> Outbox:
        """Acknowledge the events processed since the last sync (saved first: an acked event is never lost)."""
        out = Outbox()
        if self._acks_due:
            self._acks_due = False
            self.save()
            out.syncs.append(self._sync())
        return out

    def _sync(self) -> dict:
        """The next latched sync (docs/ROS.md, The link): numbered and built in one go, so a higher
        number always says the later state."""
        with self._sync_lock:
            self.sync_seq += 1
            cur = self.model.current
            return sync_message(self.sync_seq, self.inbox, self.answer, self.hold, None if cur is None else cur.number,
                                self.verdict, self.run_id)

    # ---- planning --------------------------------------------------------------------------------
    def plan_with_method(self, instance, time_limit: float):
        """(plan, method used) by the configured method under the planner contract, with its fallback."""
        s = self.settings
        opts = {"samples": int(s.samples), "time_limit": time_limit}
        if s.model:
            opts["model"] = s.model
        return registry.plan_or_fallback(instance, s.method, **opts)

    def run_job(self, job: ReplanJob, plan_fn=None) -> Outbox:
        """Plan `job` now (this call blocks for the replan): fold the queued changes in, plan with
        `plan_fn(instance, time_limit) -> (plan, method used)` (default: `plan_with_method`), check,
        save, and release the revision; or release the fleet and say why not."""
        out = Outbox()
        try:
            self._plan_once(job, plan_fn or self.plan_with_method, out)
        except Exception as e:  # keep the planner alive and say why
            if self.stopped:
                return out
            out.log("error", f"replan failed: {type(e).__name__}: {e}")
            self.last_error = f"{type(e).__name__}: {e}"
            self._release(out)
        finally:
            self.planning = False
            out.status = True
        return out

    def _plan_once(self, job: ReplanJob, plan_fn, out: Outbox):
        t_start = time.perf_counter()  # latency of the whole replan: fold in, plan, check, persist
        m = self.model
        self._plan_settings()
        try:
            work = (m.initial_job() if job.kind == "initial" else
                    m.prepare(job.horizon_s, self._report(), self.estimate) if self.settings.learn_world else
                    m.prepare(job.horizon_s))
        except InputError as e:
            self._failed(self._next_rev(), str(e), out)
            out.log("warning", f"cannot fold the queued changes in: {e}")
            self._release(out)
            return
        t0 = time.perf_counter()
        # the budget is for the whole replan: what folding took, and a reserve for the check and the save
        budget = float(self.settings.replan_time_budget)
        plan, used = plan_fn(work.instance, max(0.05, (1.0 - BOOKKEEPING_SHARE) * budget - (t0 - t_start)))
        fb = plan.planner.get("fallback")
        self.fallback_reason = f"{self.settings.method}: {fb}" if fb else None
        if fb:
            out.log("warning", self.fallback_reason)
        self.method_in_use = used
        if self.stopped:
            return  # shutting down: the saved state keeps the revision (and the hold) as they were
        latency = time.perf_counter() - t0
        if job.kind != "initial" and not self._fleet_holds_for(work.revision, job.horizon_s):
            # the fleet went past the horizon (it could not hold there): this plan would rewrite what
            # agents have done; the changes stay queued for the next recharge event or lost-agent check
            out.log("warning", f"the fleet did not hold at {job.horizon_s / 60:.1f} min for revision "
                               f"{work.revision}; dropped that replan, the changes stay queued")
            self._lost_replan_rev = None
            self._release(out)
            return
        try:
            with m.lock:  # persisted before anyone can see the new revision
                rev = m.accept(work, plan, latency, used)
                self.save()
        except InputError as e:
            if used == FALLBACK_METHOD:
                self._failed(work.revision, str(e), out)
                self._release(out)
                return
            out.log("warning", f"{used} plan refused ({e}); trying {FALLBACK_METHOD}")
            plan = fallback_plan(work.instance)
            latency = time.perf_counter() - t0
            try:
                with m.lock:
                    rev = m.accept(work, plan, latency, FALLBACK_METHOD)
                    self.save()
                self.fallback_reason = f"{used} plan refused: {e}"
            except InputError as e2:
                self._failed(work.revision, str(e2), out)
                self._release(out)
                return
        self._planned_draw = _draw(work.instance.params)
        latency = time.perf_counter() - t_start
        self.latencies.append(round(latency, 4))
        if len(self.latencies) > LATENCIES_KEEP + 1:  # the initial plan's and the last ones: status stays small
            del self.latencies[1:-LATENCIES_KEEP]
        if self.last_error and self.last_error.startswith("replanning without"):
            self.last_error = None
        out.log("info", f"revision {rev.number} ({used}, {latency * 1000:.0f} ms"
                        f"{', ' + job.reason if job.reason else ''}): predicted mission "
                        f"{rev.mission_time_s / 60:.1f} min")
        now = self.clock()
        for name in list(rev.instance.team.uavs) + list(rev.instance.team.ugvs):
            self._last_seen.setdefault(name, now)
        out.plans.append(self._release_of(rev))
        out.syncs.append(self._sync())  # the fleet carries on once it has this revision (the hold names it)
        for c in m.folded:
            if c.msg.request_id:
                self._result({"request_id": c.msg.request_id, "topic": c.kind, "status": "folded",
                              "revision": rev.number}, out)

    def _fleet_holds_for(self, revision: int, horizon_s: float) -> bool:
        """False when the fleet state shows the fleet past `horizon_s` without holding for `revision`.
        A fleet that reports no holds (or no state) contradicts nothing; one still before the horizon
        gets `hold_wait_s` to show the hold (its state comes in on another thread)."""
        polls = math.ceil(self.hold_wait_s / HOLD_POLL_S)  # counted, not timed: a test's frozen clock ends it too
        for i in range(polls + 1):
            fs = self.fleet_state
            if not fs or "hold" not in fs:
                return True
            hold = fs.get("hold") or {}
            if hold.get("revision") == revision and abs(float(hold.get("t", -1.0)) - horizon_s) < 1e-3:
                return True
            if float(fs.get("t", 0.0)) > horizon_s + 1e-3:
                return False
            if i < polls:
                self.sleep(HOLD_POLL_S)
        return True  # still before the horizon: the revision can take effect there

    def _failed(self, revision: int, reason: str, out: Outbox):
        self.model.replan_failed(types.SimpleNamespace(revision=revision), reason)
        if self.model.lost:
            cur = self.model.current
            self.last_error = (f"replanning without the lost agent(s) {', '.join(sorted(self.model.lost))} failed: "
                               f"{reason}; keeping revision {cur.number if cur else None} as the best partial plan")
            out.log("error", self.last_error)

    def _release(self, out: Outbox):
        """The replan the fleet holds for will not come: no hold any more (the revision stays)."""
        self._failed_at = self.horizon_s
        self.hold = None
        self.save()
        out.syncs.append(self._sync())

    def _release_of(self, rev: Revision) -> PlanRelease:
        visited = self.model.visited_or_committed() & set(self.model.reported_visited)
        return PlanRelease(rev, self.model.team.to_dict(), visited)

    def _next_rev(self) -> int:
        return self.model.next_number()

    def _current_number(self) -> int:
        cur = self.model.current
        return 0 if cur is None else cur.number

    # ---- status ----------------------------------------------------------------------------------
    def status(self) -> dict:
        """The /coroute/status message (docs/ROS.md)."""
        m = self.model
        with m.lock:
            cur = m.current
            return {
                "t": round(self.sim_t, 3),
                "revision": None if cur is None else cur.number,
                "effective_s": None if cur is None else cur.effective_s,
                "predicted_mission_s": None if cur is None else round(cur.mission_time_s, 3),
                **m.counts(),
                "team": m.team.to_dict(),
                "replans": m.replans,
                "planning": self.planning,
                "replan_horizon_s": self.horizon_s if self.planning else None,
                "last_replan_latency_s": self.latencies[-1] if self.latencies else None,
                "latencies_s": list(self.latencies),
                "method": self.settings.method,
                "method_in_use": self.method_in_use,
                "fallback": self.fallback_reason,
                "last_refusal": m.last_refusal,
                "last_accepted": self.last_accepted,
                "notes": m.notes[-5:],
                "lost": sorted(m.lost),
                "error": m.error or self.last_error,
                "mission_complete": self.complete,
                "battery_reserve": m.base.params.battery_reserve,
                "world_estimate": self.estimate.summary(m.base.params),
                "landing_forecasts": {f.uav: {"point": f.point,
                                              "battery_share": round(f.battery_j / m.base.params.uav_battery_j, 4),
                                              "late_s": round(f.late_s, 1)} for f in self.forecasts},
                "pid": os.getpid(),
            }

    def health(self, status: dict) -> tuple:
        """(level, message, values) of the diagnostics for `status`: level 2 when the remaining team
        cannot finish, 1 with a fallback or an error, else 0."""
        level = 2 if (self.model.error or (self.last_error and self.model.lost)) else (
            0 if not (status["fallback"] or status["error"]) else 1)
        message = status["error"] or status["fallback"] or ("planning" if status["planning"] else "ok")
        values = {k: status[k] for k in ("revision", "predicted_mission_s", "visited", "remaining", "replans",
                                         "last_replan_latency_s", "method_in_use")}
        return level, message, values


def _draw(params) -> float:
    """Joules per metre of the battery a plan may use: what a world change is measured in (a higher
    energy per metre and a larger reserve both shorten every sortie)."""
    return params.energy_per_m / (1.0 - params.battery_reserve)
