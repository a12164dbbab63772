"""A simulated fleet that executes a whole-mission plan under the rules of docs/PROBLEM.md, event by event.

This is the mock fleet's body (the ROS node only feeds it time and plans and publishes what it
reports). It does not call the plan simulator: each vehicle follows its own route, timed by the one
kernel (problem/rules.py): UAV legs (time, energy, the battery check), UGV drives along the
true road shape, and a recharge that starts only when the UAV has landed on a ground point and its
UGV is there and free, and lasts what the kernel says. Anything that breaks a rule is reported as
a violation (and the vehicle carries on, so every problem is seen). `executed()` is what actually
happened, as a `coroute.plan/1` with times, for `coroute check` against `instance`.

The world it plays may differ from the model (mission/disturbance.py, off by default): each leg,
drive and recharge takes the kernel's time and energy times the world's factors, and the battery
holds what the world's battery health leaves of its rating. A UAV whose battery runs empty mid-leg
is down where it ran empty (a `battery_depleted` event and a violation; lost for good); one that
lands inside the reserve breaks the reserve rule and flies on.

Replacing the plan (`load`) keeps what has been done: the new route of each agent must start with
the steps it has done or is doing; steps from the new plan's `committed` count on wait for its
`effective_s`. One change to a step under way is taken: a UAV flying to a visit or to its landing
may be turned around in the air, its leg ending at a waypoint (an aerial task of the new instance)
where it will be at `effective_s` (within TURN_TOLERANCE_M); it flies on from there.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..problem.instance import Instance
from ..simulation.plan import RECHARGE, VISIT, Plan, Step
from ..problem.params import VehicleParams
from ..problem.rules import BATTERY_SLACK_J, Rules, rules_of
from .disturbance import World

HOLD_EPS_S = 1e-3  # = mission.commit.EPS_S: a step starting this close to a horizon is not committed
# how far a waypoint that ends a leg under way may lie from where the UAV will be at the horizon: the
# report's rounding (x, y to the cm, the velocity to the mm/s over a minute or two); no more, so a
# revision planned from where the UAV is not is refused
TURN_TOLERANCE_M = 5.0
IDLE, FLYING, DRIVING, WAITING, RECHARGING = "idle", "flying", "driving", "waiting", "recharging"


@dataclass
class Event:
    t: float
    type: str  # visit | landed | arrived | recharge_start | recharge_end | violation | routes_done | joined
    agent: str
    data: dict = field(default_factory=dict)
    needs_ack: bool = False

    def to_dict(self) -> dict:
        return {"t": self.t, "type": self.type, "agent": self.agent, **self.data}


@dataclass
class Agent:
    name: str
    kind: str  # uav | ugv
    x: float
    y: float
    t_free: float  # may start its next step from this time on
    route: list = field(default_factory=list)
    k: int = 0  # next step (or the one under way)
    mode: str = IDLE
    floor_from: int = 0  # steps with index >= floor_from wait for floor_s
    floor_s: float = 0.0
    battery: float = 0.0  # UAV
    node: int = -1  # UGV: road node where it is (or last passed)
    # motion under way
    t0: float = 0.0
    t1: float = 0.0
    path: list = field(default_factory=list)  # [(t, x, y, node)] waypoints of the motion under way
    arrived_s: float = 0.0
    partner: str | None = None
    rc_end: float = 0.0
    executed: list = field(default_factory=list)  # dict steps with times
    active: bool = True
    lost: bool = False
    dead: bool = False  # stopped for good (simulated failure): does nothing more, reports nothing
    dying: bool = False  # dies once the recharge under way ends
    released: bool = False  # UGV: the recharge it drives to was dropped; it stops at the point and goes on
    energy: float = 0.0  # UAV: energy of the leg under way
    depleting: bool = False  # UAV: the leg under way ends where the battery runs empty
    leg: dict = field(default_factory=dict)  # UAV: time and energy the world took for its last landing leg
    full_leg: list = field(default_factory=list)  # UAV: [arrival s, joules] of the whole leg under way


class Fleet:
    def __init__(self, instance: Instance, plan: Plan, effective_s: float = 0.0, committed: dict | None = None,
                 world: World | None = None):
        self.t = 0.0
        self.world = world or World()
        self.agents: dict = {}
        self.violations: list = []
        self.instance = None
        self.plan = None
        self.revision = 0
        self._pending_events: list = []
        self.load(instance, plan, effective_s, committed or {})

    # ---- plans ----------------------------------------------------------------------------
    def load(self, instance: Instance, plan: Plan, effective_s: float, committed: dict, revision: int | None = None):
        """Follow a new whole-mission plan from now on. A revision that would change what an agent has
        done or is doing is refused as a whole (the old plan goes on); returns the problems found."""
        problems = []
        routes = {}
        # a refusal says which revision it refuses and which one the fleet flies on (the planner replans from that)
        refused = {"refused": self.revision + 1 if revision is None else revision, "revision": self.revision}
        if self.instance is None:  # the vehicles as they are: later instances may carry the planner's estimates
            self.vehicle_rules = rules_of(instance)
        for name in instance.team.failed:  # the planner has given up on them: they stop (after a recharge under way)
            self.kill(name)
        for name in instance.team.uavs + instance.team.ugvs:
            kind = "uav" if name in instance.team.uavs else "ugv"
            route = list((plan.uavs if kind == "uav" else plan.ugvs).get(name, []))
            routes[name] = (kind, route)
            a = self.agents.get(name)
            turn = None if a is None else lambda p, a=a: self._can_turn(a, instance, p, effective_s)
            if a is not None and not a.dead and not a.dying and not keeps_history(a.kind, a.mode, a.k, a.route, route,
                                                                                  turn):
                problems.append(self._violate(a, "plan_rewrites_history",
                                              f"revision {revision} changes steps {name} has done or is doing "
                                              f"(step {a.k}, {a.mode}); revision refused", **refused))
        for name, a in self.agents.items():
            if name not in routes:
                problems.append(self._violate(a, "agent_dropped", f"revision {revision} has no route for {name}; "
                                              "revision refused", **refused))
        if problems and self.instance is not None:
            return problems
        for name, (kind, route) in routes.items():
            a = self.agents.get(name)
            if a is None:
                if kind == "uav":
                    s = instance.uav_start(name)
                    task = instance.task(s.at)
                    a = Agent(name, kind, task.x, task.y, s.ready_s,
                              battery=min(s.battery_j, self._full_j()))
                    a.node = task.road_node if task.is_ground else -1
                else:
                    s = instance.ugv_start(name)
                    x, y = instance.roads.nodes[s.at_node]
                    a = Agent(name, kind, float(x), float(y), s.ready_s, node=s.at_node)
                self.agents[name] = a
                if self.instance is not None:
                    self._pending_events.append(Event(max(self.t, s.ready_s), "joined", name, {"kind": kind}))
            if a.dead or a.dying:  # what it has done, and a recharge it is doing
                a.route = a.route[:a.k + (1 if a.dying else 0)]
            else:
                if turns_mid_leg(a.kind, a.mode, a.k, a.route, route):
                    self._end_leg_at(a, instance.task(route[a.k].point))
                self._retarget(a, route)
                a.route = route
            a.floor_from = committed.get(name, 0)
            a.floor_s = effective_s
        self.instance, self.plan = instance, plan
        self.params = instance.params
        self.rules = rules_of(instance)  # the plan's rules: its reserve
        self._routes_done_sent = False
        self.revision = revision if revision is not None else self.revision + 1
        return problems

    def _can_turn(self, a: Agent, instance: Instance, point: str, t_s: float) -> bool:
        """Can UAV `a`, flying to a visit or a landing, end its leg under way at `point` of `instance`? Only
        where it will be at `t_s` (within TURN_TOLERANCE_M), a time it has not passed, before it
        gets to the leg's end."""
        if a.kind != "uav" or a.mode != FLYING or len(a.full_leg) != 2 or not instance.has_task(point):
            return False
        t_full = a.full_leg[0]
        if self.t > t_s + HOLD_EPS_S or t_s >= t_full - HOLD_EPS_S:
            return False
        t0, x0, y0 = a.path[0][:3]
        aim, w = self.instance.task(a.route[a.k].point), instance.task(point)
        f = (t_s - t0) / (t_full - t0) if t_full > t0 else 0.0
        return math.hypot(w.x - (x0 + f * (aim.x - x0)), w.y - (y0 + f * (aim.y - y0))) <= TURN_TOLERANCE_M

    def _end_leg_at(self, a: Agent, waypoint):
        """The leg under way ends at `waypoint` (a share of it, at the leg's own time and energy per
        metre), unless the battery runs empty before it gets there."""
        t0, x0, y0, n0 = a.path[0]
        aim = self.instance.task(a.route[a.k].point)
        f = min(1.0, math.hypot(waypoint.x - x0, waypoint.y - y0) / max(math.hypot(aim.x - x0, aim.y - y0), 1e-9))
        t1, joules = t0 + f * (a.full_leg[0] - t0), f * a.full_leg[1]
        if a.depleting and joules > max(a.battery, 0.0) + BATTERY_SLACK_J:
            return  # it runs empty before the waypoint, where it would have
        a.t1, a.energy, a.depleting, a.full_leg = t1, joules, False, [t1, joules]
        a.path = [(t0, x0, y0, n0), (t1, waypoint.x, waypoint.y, -1)]

    def _retarget(self, a: Agent, route: list):
        """A recharge under way but not started, changed by a new revision (docs/ROS.md, Reliability)."""
        if not _releasable(a) or (len(route) > a.k and _key(route[a.k]) == _key(a.route[a.k])):
            return
        if a.kind == "uav":
            if a.mode == WAITING and route[a.k].action == VISIT:  # landed for nothing: the landing is a visit
                a.executed.append({"visit": route[a.k].point, "arrive_s": a.arrived_s, "start_s": a.arrived_s,
                                   "end_s": a.arrived_s, "measured": dict(a.leg)})
                a.mode, a.t_free, a.k = IDLE, max(a.arrived_s, self.t), a.k + 1
            return
        if a.mode == WAITING:
            a.mode, a.t_free = IDLE, max(a.arrived_s, self.t)
        else:
            a.released = True

    def _full_j(self) -> float:
        """What a full battery holds in this world."""
        return self.world.battery_health * self.vehicle_rules.full_j

    def kill(self, name: str):
        """Simulate a failure: the agent stops for good (after the recharge it is doing, if any)."""
        a = self.agents.get(name)
        if a is None or a.dead:
            return
        if a.mode == RECHARGING:
            a.dying = True
            return
        a.dead = True

    # ---- time -------------------------------------------------------------------------------
    def _next_time(self, a: Agent) -> float | None:
        if not a.active or a.dead:
            return None
        if a.mode in (FLYING, DRIVING):
            return a.t1
        if a.mode == RECHARGING:
            return a.rc_end
        if a.mode == IDLE and a.k < len(a.route):
            t = a.t_free
            if a.k >= a.floor_from:
                t = max(t, a.floor_s)
            return max(t, self.t)
        return None

    def next_event_time(self) -> float | None:
        if self._pending_events:
            return self.t
        ts = [t for t in (self._next_time(a) for a in self.agents.values()) if t is not None]
        return min(ts) if ts else None

    def stalled(self) -> bool:
        """Nothing will happen any more under this plan (every route done, or the rest waits for an
        agent that failed)."""
        return self.next_event_time() is None

    def done(self) -> bool:
        return all(a.mode == IDLE and a.k >= len(a.route) for a in self.agents.values() if a.active and not a.dead)

    def advance(self, t_target: float, before: bool = False) -> list:
        """Run events up to `t_target` (with `before`: only those earlier than t_target - HOLD_EPS_S,
        as when holding at a replanning horizon: nothing starts at the horizon under the old plan);
        stops early right after an event that needs an ack (recharge_start, routes_done).
        Returns the events in time order."""
        out = []
        limit = t_target - HOLD_EPS_S if before else t_target + 1e-12
        while True:
            if self._pending_events:
                out.extend(self._pending_events)
                self._pending_events = []
            nxt = self.next_event_time()
            if nxt is None or nxt > limit or (before and nxt >= limit):
                if nxt is None and not self.done() and any(a.dead for a in self.agents.values()):
                    pass  # agents wait for one that failed: no deadlock of the plan; the planner plans around it
                elif nxt is None and not self._routes_done_sent:
                    self._routes_done_sent = True
                    if not self.done():
                        stuck = ", ".join(f"{a.name} at step {a.k} ({a.mode})" for a in self.agents.values()
                                          if a.active and not a.dead and a.k < len(a.route))
                        self._violate(next(iter(self.agents.values())), "deadlock",
                                      f"no vehicle can move: {stuck}", out)
                    out.append(Event(self.t, "routes_done", "fleet", {"revision": self.revision}, needs_ack=True))
                    return out
                if math.isfinite(t_target):
                    self.t = max(self.t, t_target)
                return out
            self.t = max(self.t, nxt)
            evs = self._step_at(self.t)
            out.extend(evs)
            if any(e.needs_ack for e in evs):
                return out

    _routes_done_sent = False

    def _step_at(self, t: float) -> list:
        evs = []
        for a in list(self.agents.values()):
            nt = self._next_time(a)
            if nt is None or nt > t + 1e-9:
                continue
            if a.mode == IDLE:
                self._depart(a, t, evs)
            elif a.mode == FLYING:
                self._land_or_visit(a, evs)
            elif a.mode == DRIVING:
                a.mode, a.x, a.y = WAITING, a.path[-1][1], a.path[-1][2]
                a.node, a.arrived_s, a.leg = a.path[-1][3], a.t1, {"drive_s": a.t1 - a.t0}
                if a.released:  # its recharge was dropped: stop here, go on with the new route
                    a.mode, a.t_free, a.released = IDLE, a.t1, False
                    evs.append(Event(a.t1, "arrived", a.name, {"node": a.node, "released": True}))
                else:
                    evs.append(Event(a.t1, "arrived", a.name, {"point": a.route[a.k].point}))
            elif a.mode == RECHARGING:
                self._end_recharge(a, evs)
        self._match_recharges(t, evs)
        return evs

    # ---- vehicles -------------------------------------------------------------------------------
    def _depart(self, a: Agent, t: float, evs: list):
        inst = self.instance
        s = a.route[a.k]
        if not inst.has_task(s.point):
            self._violate(a, "unknown_task", f"step {a.k}: no task point {s.point!r}", evs)
            a.k += 1
            return
        task = inst.task(s.point)
        a.t0 = t
        if a.kind == "uav":
            d = math.hypot(task.x - a.x, task.y - a.y)
            power, speed = self.world.uav_leg(a.name)
            physics = self.vehicle_rules
            a.t1 = t + physics.flight_s(d) / speed
            a.energy = physics.energy_j(d) * power / speed  # the power, for the longer or shorter time
            a.full_leg = [a.t1, a.energy]
            x1, y1 = task.x, task.y
            a.depleting = a.energy > max(a.battery, 0.0) + BATTERY_SLACK_J
            if a.depleting:  # the battery runs empty on the way: the leg ends there
                f = max(a.battery, 0.0) / a.energy
                a.t1, a.energy = t + f * (a.t1 - t), max(a.battery, 0.0)
                x1, y1 = a.x + f * (task.x - a.x), a.y + f * (task.y - a.y)
            a.path = [(t, a.x, a.y, a.node), (a.t1, x1, y1,
                                              task.road_node if task.is_ground and not a.depleting else -1)]
            a.mode = FLYING
            a.node = -1
        else:
            if s.action != RECHARGE or not task.is_ground:
                self._violate(a, "ugv_stop", f"step {a.k}: UGVs stop only for recharges at ground points "
                              f"({s.point!r})", evs)
                a.k += 1
                return
            nodes = inst.roads.path(a.node, task.road_node)
            speed, stop = self.world.ugv_drive(a.name)
            pts = self.rules.drive_waypoints(inst.roads, nodes, t)  # along the true road shape
            pts[0] = (t, a.x, a.y, a.node)
            if speed != 1.0 or stop:  # traffic: slower or faster, and held up once at the start
                pts = [pts[0]] + [(t + stop + (pt - t) / speed, x, y, n) for pt, x, y, n in pts]
            tt = pts[-1][0]
            a.path, a.t1, a.mode = pts, tt, DRIVING
            if len(nodes) == 1:
                a.path.append((tt, a.x, a.y, a.node))

    def _land_or_visit(self, a: Agent, evs: list):
        s = a.route[a.k]
        task = self.instance.task(s.point)
        a.battery -= a.energy
        if a.depleting:
            self._deplete(a, s, evs)
            return
        a.x, a.y, a.t_free = task.x, task.y, a.t1
        if not self.rules.battery_ok(a.battery):
            self._violate(a, "battery_reserve", f"landed at {s.point} inside the reserve: {a.battery:.1f} J left, "
                          f"{self.rules.reserve_j:.1f} J to keep", evs)
        # what the world took (the model may differ): the fleet measures it, as a real one logs it
        leg = {"leg_s": a.t1 - a.t0, "leg_j": a.energy}
        said = {"leg_m": math.hypot(a.path[-1][1] - a.path[0][1], a.path[-1][2] - a.path[0][2]), "leg_s": a.t1 - a.t0,
                "leg_j": a.energy, "battery_j": a.battery}
        if s.action == VISIT:
            a.mode = IDLE
            a.executed.append({"visit": s.point, "arrive_s": a.t1, "start_s": a.t1, "end_s": a.t1, "measured": leg})
            evs.append(Event(a.t1, "visit", a.name, {"point": s.point, "step": a.k, **said}))
            a.k += 1
            return
        if not task.is_ground:
            self._violate(a, "recharge_point", f"landing to recharge at {s.point!r}, not a ground point", evs)
        a.node = task.road_node if task.is_ground else -1
        a.mode, a.arrived_s, a.leg = WAITING, a.t1, leg
        # no "step": the planner reads a step in an event as the step under way (a recharge not yet started)
        evs.append(Event(a.t1, "landed", a.name, {"point": s.point, "ugv": s.partner, **said}))

    def _deplete(self, a: Agent, s: Step, evs: list):
        """The battery ran empty mid-leg: the UAV is down where it is, lost for good."""
        a.x, a.y = a.path[-1][1], a.path[-1][2]
        a.battery, a.depleting, a.mode = 0.0, False, IDLE
        a.dead = a.lost = True
        self._violate(a, "battery", f"battery empty at ({a.x:.0f}, {a.y:.0f}) on the way to {s.point}: "
                      f"{a.name} is down", evs)
        evs.append(Event(a.t1, "battery_depleted", a.name, {"x": a.x, "y": a.y, "point": s.point, "step": a.k}))

    def _match_recharges(self, t: float, evs: list):
        for u in self.agents.values():
            if u.kind != "uav" or u.mode != WAITING or u.dead:  # a UAV that failed on the ground is not recharged
                continue
            s = u.route[u.k]
            g = self.agents.get(s.partner)
            if g is None or g.kind != "ugv" or g.dead:
                continue
            if g.mode != WAITING or g.route[g.k].partner != u.name or g.route[g.k].point != s.point:
                continue
            if any(o.mode == RECHARGING and o.partner == g.name for o in self.agents.values() if o.kind == "uav"):
                self._violate(g, "one_uav_per_ugv", f"{g.name} is already recharging a UAV", evs)
                continue
            start, end = self.rules.recharge(u.arrived_s, g.arrived_s, u.battery)
            end = start + (end - start) * self.world.recharge_factor(u.name)
            for a, partner in ((u, g.name), (g, u.name)):
                a.mode, a.partner, a.rc_end, a.t0 = RECHARGING, partner, end, start
            evs.append(Event(start, "recharge_start", u.name,
                             {"ugv": g.name, "point": s.point, "end_s": end,
                              "battery_j": u.battery, "revision": self.revision, "step": u.k, "ugv_step": g.k},
                             needs_ack=True))

    def _end_recharge(self, a: Agent, evs: list):
        if a.mode != RECHARGING:
            return
        s = a.route[a.k]
        rec = {"recharge": s.point, ("ugv" if a.kind == "uav" else "uav"): a.partner,
               "arrive_s": a.arrived_s, "start_s": a.t0, "end_s": a.rc_end}
        rec["measured"] = {**a.leg, "recharge_s": a.rc_end - a.t0}
        if a.kind == "uav":
            rec["measured"]["battery_after_j"] = self._full_j()
        a.executed.append(rec)
        a.mode, a.t_free, a.k, a.leg = IDLE, a.rc_end, a.k + 1, {}
        if a.kind == "uav":
            a.battery = self._full_j()
            evs.append(Event(a.rc_end, "recharge_end", a.name, {"ugv": a.partner, "point": s.point,
                                                                "battery_j": a.battery}))
        a.partner = None
        if a.dying:
            a.dead, a.dying = True, False

    def _violate(self, a: Agent, rule: str, message: str, evs: list | None = None, **data):
        v = {"t": self.t, "agent": a.name, "rule": rule, "message": message}
        self.violations.append(v)
        event = Event(self.t, "violation", a.name, {"rule": rule, "message": message, **data})
        (self._pending_events if evs is None else evs).append(event)
        return v

    # ---- observation ------------------------------------------------------------------------------
    def pose(self, name: str, t: float | None = None) -> tuple:
        """(x, y, heading, vx, vy) of an agent at time t (default now)."""
        a = self.agents[name]
        t = self.t if t is None else t
        if a.mode in (FLYING, DRIVING) and len(a.path) >= 2:
            segs = list(zip(a.path, a.path[1:]))
            for (ta, xa, ya, _), (tb, xb, yb, _) in segs:
                if t <= tb or (ta, tb) == (segs[-1][0][0], segs[-1][1][0]):
                    f = 0.0 if tb <= ta else min(max((t - ta) / (tb - ta), 0.0), 1.0)
                    dx, dy, dt = xb - xa, yb - ya, max(tb - ta, 1e-9)
                    return xa + f * dx, ya + f * dy, math.atan2(dy, dx), dx / dt, dy / dt
        return a.x, a.y, 0.0, 0.0, 0.0

    def battery(self, name: str, t: float | None = None) -> float:
        a = self.agents[name]
        t = self.t if t is None else t
        if a.kind == "uav" and a.mode == FLYING and a.t1 > a.t0:
            f = min(max((t - a.t0) / (a.t1 - a.t0), 0.0), 1.0)
            return a.battery - f * a.energy
        if a.kind == "uav" and a.mode == RECHARGING and a.rc_end > a.t0:
            f = min(max((t - a.t0) / (a.rc_end - a.t0), 0.0), 1.0)
            return a.battery + f * (self._full_j() - a.battery)
        return a.battery

    def agent_report(self, name: str) -> dict:
        """What the fleet's state message says of one agent: kind, position, mode, the step of its
        route under way and the route's length, and a UAV's battery and, flying, its velocity
        (docs/ROS.md, fleet/state)."""
        a = self.agents[name]
        x, y = self.pose(name)[:2]
        info = {"kind": a.kind, "x": round(x, 2), "y": round(y, 2), "mode": a.mode, "step": a.k, "steps": len(a.route)}
        if a.kind == "uav":
            info["battery_j"] = round(self.battery(name), 1)
            if a.mode == FLYING:  # where it will be: the planner may end the leg there (a waypoint)
                vx, vy = self.pose(name)[3:]
                info["vx"], info["vy"] = round(vx, 3), round(vy, 3)
        return info

    def state_report(self, hidden=()) -> dict:
        """The fleet's state message (the mock fleet node adds its link's fields), every agent but `hidden`."""
        return {"t": round(self.t, 3), "revision": self.revision, "stalled": self.stalled(),
                "agents": {name: self.agent_report(name) for name in self.agents if name not in hidden}}

    def executed(self) -> Plan:
        """What the fleet has done so far, as a plan (times included)."""
        uavs = {n: [_step(d) for d in a.executed] for n, a in self.agents.items() if a.kind == "uav"}
        ugvs = {n: [_step(d) for d in a.executed] for n, a in self.agents.items() if a.kind == "ugv"}
        timings = {n: [{k: d[k] for k in ("arrive_s", "start_s", "end_s")} for d in a.executed]
                   for n, a in self.agents.items()}
        ends = [0.0]
        for n, a in self.agents.items():
            ends.append(a.executed[-1]["end_s"] if a.executed else self._start_ready(n))
        info = {"method": "executed", "revision": self.revision, "measured_mission_time_s": max(ends)}
        if not self.world.disturbance.is_none:  # the world that played it (mission/disturbance.py)
            info["world"] = self.world.to_dict()
        # what each leg, drive and recharge took in that world: the simulator replays the plan with it
        measured = {n: [d.get("measured") for d in a.executed] for n, a in self.agents.items()}
        return Plan(self.instance.name, uavs, ugvs, max(ends), info, timings, measured)

    def executed_for_check(self) -> Plan:
        """`executed()` with its mission time claimed only where the plan format can state it: an agent
        that waited idle before a later revision moved it again has no wait step in coroute.plan/1,
        so the simulator recomputes it leaving earlier; then the claim is left out (and said why)."""
        from ..simulation.simulator import simulate

        plan = self.executed()
        res = simulate(self.instance, plan, check_claim=False)
        if res.feasible and abs(res.mission_time_s - plan.mission_time_s) > 0.1:
            plan.planner["note"] = (f"measured {plan.mission_time_s:.1f} s, the simulator recomputes "
                                    f"{res.mission_time_s:.1f} s: an agent waited idle before a replan moved it "
                                    "again, and coroute.plan/1 has no wait step; mission_time_s left out")
            plan.mission_time_s = None
        return plan

    def _start_ready(self, name: str) -> float:
        inst = self.instance
        return (inst.uav_start(name) if name in inst.team.uavs else inst.ugv_start(name)).ready_s

    def visited(self) -> set:
        out = {self.instance.depot}
        for a in self.agents.values():
            out.update(d.get("visit") or d.get("recharge") for d in a.executed)
        return out


def _releasable(a: Agent) -> bool:
    """Is the agent bound for a recharge it has not started (flying or driving to it, or waiting there)?"""
    return _bound_for_recharge(a.mode, a.k, a.route)


def _bound_for_recharge(mode: str, k: int, route: list) -> bool:
    return mode in (FLYING, DRIVING, WAITING) and k < len(route) and route[k].action == RECHARGE


def turns_mid_leg(kind: str, mode: str, k: int, route: list, new_route: list) -> bool:
    """Does `new_route` turn a UAV flying to a visit or a landing (step `k` of `route`) around in the
    air: the steps before it kept, and the leg under way ending at another point, a waypoint, visited
    instead?"""
    return (kind == "uav" and mode == FLYING and k < len(route) and route[k].action in (VISIT, RECHARGE)
            and len(new_route) > k and new_route[k].action == VISIT and new_route[k].point != route[k].point
            and [_key(s) for s in new_route[:k]] == [_key(s) for s in route[:k]])


def keeps_history(kind: str, mode: str, k: int, route: list, new_route: list, turns_at=None) -> bool:
    """Does the fleet take `new_route` for an agent at step `k` of `route`, in `mode` (the modes of
    its state message)? Only if it keeps every step done or under way, but for a recharge not
    started yet, which may be given up (a UAV's: for a visit of that point, or a recharge there on
    another UGV), and a leg under way that `new_route` ends at a waypoint (`turns_mid_leg`) where
    `turns_at(waypoint)` says the UAV can. The planner reads the fleet's state by this rule too:
    a revision it breaks for some agent is one the fleet can never take."""
    if turns_at is not None and turns_mid_leg(kind, mode, k, route, new_route):
        return bool(turns_at(new_route[k].point))
    if _bound_for_recharge(mode, k, route) and [_key(s) for s in new_route[:k]] == [_key(s) for s in route[:k]]:
        if kind == "ugv" or (len(new_route) > k and new_route[k].point == route[k].point):
            return True
    done = k + (0 if mode == IDLE else 1)
    return [_key(s) for s in new_route[:done]] == [_key(s) for s in route[:done]]


AGENT_FIELDS = ("name", "kind", "x", "y", "t_free", "k", "mode", "floor_from", "floor_s", "battery", "node", "t0",
                "t1", "arrived_s", "partner", "rc_end", "active", "lost", "dead", "dying", "released", "energy",
                "depleting", "leg", "full_leg")


def fleet_to_dict(f: "Fleet") -> dict:
    """Everything the fleet knows, as JSON (the mock fleet's state file)."""
    agents = {}
    for n, a in f.agents.items():
        d = {k: getattr(a, k) for k in AGENT_FIELDS}
        d["route"] = [[s.action, s.point, s.partner] for s in a.route]
        d["path"] = [list(p) for p in a.path]
        d["executed"] = list(a.executed)
        agents[n] = d
    return {"schema": "coroute.fleet/1", "t": f.t, "revision": f.revision, "violations": list(f.violations),
            "instance": f.instance.to_dict(), "plan": f.plan.to_dict(), "agents": agents,
            "routes_done_sent": f._routes_done_sent, "world": f.world.to_dict(),
            "vehicles": f.vehicle_rules.params.to_dict(),
            "pending_events": [{"t": e.t, "type": e.type, "agent": e.agent, "data": e.data, "needs_ack": e.needs_ack}
                               for e in f._pending_events]}


def fleet_from_dict(d: dict) -> "Fleet":
    from ..problem.errors import InputError

    if not isinstance(d, dict) or d.get("schema") != "coroute.fleet/1":
        raise InputError("state_file", "not a coroute.fleet/1 document")
    inst, plan = Instance.from_dict(d["instance"]), Plan.from_dict(d["plan"])
    f = Fleet.__new__(Fleet)
    f.t, f.revision, f.violations = float(d["t"]), int(d["revision"]), list(d["violations"])
    f.instance, f.plan, f.params, f.rules = inst, plan, inst.params, rules_of(inst)
    f.world = World.from_dict(d.get("world"))
    f.vehicle_rules = Rules(VehicleParams.from_dict(d["vehicles"])) if "vehicles" in d else f.rules
    f._routes_done_sent = bool(d.get("routes_done_sent", False))
    f._pending_events = [Event(e["t"], e["type"], e["agent"], dict(e["data"]), bool(e["needs_ack"]))
                         for e in d.get("pending_events", [])]
    f.agents = {}
    for n, ad in d["agents"].items():
        a = Agent(**{k: ad[k] for k in AGENT_FIELDS if k in ad})  # fields added since take their defaults
        a.route = [Step(*s) for s in ad["route"]]
        a.path = [tuple(p) for p in ad["path"]]
        a.executed = list(ad["executed"])
        f.agents[n] = a
    return f


def _key(s: Step):
    return (s.action, s.point, s.partner)


def _step(d: dict) -> Step:
    if "visit" in d:
        return Step(VISIT, d["visit"])
    return Step(RECHARGE, d["recharge"], d.get("ugv") or d.get("uav"))
