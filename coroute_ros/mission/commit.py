"""Which steps of a running plan are committed at a replanning horizon, and the mission state there.

A replan takes effect at horizon H (the end of the recharge that triggered it: the paper plans
during the recharge). Every step an agent has *started* before H (UAV: left for the point; UGV:
left for the recharge) stays as planned, and so does every step those pull in through recharge
pairing (a committed UAV recharge commits the UGV's side and everything the UGV does before it,
and vice versa), so a UGV never turns around mid-drive and each committed recharge keeps both
partners. A UAV that is leaving the team is committed up to its next landing; a lost agent only to
what the fleet reported it doing. What follows the
committed prefixes is the new plan, planned from the state `state_after` describes.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..problem.instance import MissionState, UavState, UgvState
from ..simulation.plan import RECHARGE, VISIT, Plan, Step
from ..problem.rules import pair_recharges, rules_of

EPS_S = 1e-3


def recharge_pairs(plan):
    """(uav, k_uav) <-> (ugv, k_ugv) for every recharge, as the simulator pairs them (rules.pair_recharges)."""
    u2g, _ = pair_recharges(plan.uavs, plan.ugvs)
    return u2g, {v: k for k, v in u2g.items()}


def committed_counts(plan, timelines: dict, horizon_s: float, land: frozenset = frozenset(),
                     caps: dict | None = None, skip: set = frozenset(), started: dict | None = None) -> dict:
    """agent -> number of leading steps that stay as they are when a replan takes effect at `horizon_s`.
    `caps`: agent -> at most this many (nothing pulls it further); `skip`: (agent, step) that pull nothing;
    `started`: agent -> steps the fleet reports done or under way (kept though the plan's times say
    they start later: the world is ahead of them)."""
    routes = {**plan.uavs, **plan.ugvs}
    caps, started = caps or {}, started or {}
    n = {}
    for a, steps in routes.items():
        tl = timelines.get(a, [])
        k = 0
        while k < len(steps) and k < len(tl) and tl[k].depart_s < horizon_s - EPS_S:
            k += 1
        k = max(k, min(started.get(a, 0), len(steps), len(tl)))
        n[a] = min(k, caps.get(a, k))
    for u in land:  # leaving UAVs fly on to their next landing
        steps = plan.uavs.get(u, [])
        k = n.get(u, 0)
        if 0 < k < len(steps) and steps[k - 1].action != RECHARGE:
            while k < len(steps) and steps[k].action != RECHARGE:
                k += 1
            n[u] = min(k + 1, len(steps), caps.get(u, len(steps)))
    u2g, g2u = recharge_pairs(plan)
    changed = True
    while changed:
        changed = False
        for (a, ka), (b, kb) in list(u2g.items()) + list(g2u.items()):
            if (a, ka) in skip or (b, kb) in skip:
                continue
            if ka < n.get(a, 0) and n.get(b, 0) <= kb and kb + 1 <= caps.get(b, kb + 1):
                n[b] = kb + 1
                changed = True
    return n


@dataclass
class Commitment:
    """What stays of the current plan at a horizon: `counts` (agent -> leading steps kept);
    `converted` (UAV -> index of a recharge it has left for on a lost UGV: kept as a visit of that
    point, the UAV lands there and goes on from it with the battery it has); `released` (UGV ->
    index of a recharge it has left for whose UAV will not come: dropped, the UGV ends that drive
    at the point and goes on from there)."""

    counts: dict
    converted: dict = field(default_factory=dict)
    released: dict = field(default_factory=dict)

    def prefixes(self, plan, timelines) -> tuple:
        """(plan, timelines) of the kept steps only, converted steps as visits."""
        routes, tls = {}, {}
        for a, steps in {**plan.uavs, **plan.ugvs}.items():
            k = self.counts.get(a, 0)
            routes[a], tls[a] = list(steps[:k]), list(timelines.get(a, []))[:k]
            if a in self.converted:
                ku = self.converted[a]
                routes[a][ku] = Step(VISIT, steps[ku].point)
                if ku < len(tls[a]):
                    t = tls[a][ku]
                    tls[a][ku] = replace(t, action=VISIT, partner=None, start_s=t.arrive_s, end_s=t.arrive_s)
        return (Plan(plan.instance, {u: routes[u] for u in plan.uavs}, {g: routes[g] for g in plan.ugvs}, None,
                     dict(plan.planner)), tls)


def commitment(plan, timelines: dict, horizon_s: float, land: frozenset = frozenset(),
               lost_done: dict | None = None, turned: dict | None = None, started: dict | None = None) -> Commitment:
    """`committed_counts`, and then recharges that will not happen released: a lost agent `a` does
    only the first `lost_done[a]` steps of its route, the ones the fleet reported done or under way
    (a UGV: the recharges it started; a UAV: its visits, and a recharge it had started), and a UAV
    turned around in the air only the first `turned[a]` (those before its leg under way); a UAV
    committed to a later recharge on a lost UGV ends its commitment there (a visit of the point if
    it has left for it); a UGV committed to a recharge with a UAV whose commitment ends before it
    (lost, turned, or released) is released at that point; and so on until every kept recharge
    keeps both partners."""
    caps = {a: int(n) for a, n in {**(lost_done or {}), **(turned or {})}.items()}
    if not caps:
        return Commitment(committed_counts(plan, timelines, horizon_s, land, started=started))
    converted, released = {}, {}
    u2g, g2u = recharge_pairs(plan)
    while True:
        n = committed_counts(plan, timelines, horizon_s, land, caps, set(converted.items()), started)
        bad = None
        for (a, ka), (b, kb) in list(u2g.items()) + list(g2u.items()):
            if (a, ka) in converted.items() or (b, kb) in converted.items():
                continue
            if ka < n.get(a, 0) and n.get(b, 0) <= kb:  # a keeps a recharge its partner will not do
                if bad is None or ka < bad[1]:
                    bad = (a, ka)
        if bad is None:
            return Commitment(n, converted, released)
        a, ka = bad
        tl = timelines.get(a, [])
        left = ka < len(tl) and tl[ka].depart_s < horizon_s - EPS_S
        if a in plan.uavs and left:
            converted[a] = ka
            caps[a] = ka + 1
        else:
            caps[a] = ka
            if left:
                released[a] = ka
        converted = {u: k for u, k in converted.items() if k < caps.get(u, 10 ** 9)}
        released = {g: k for g, k in released.items() if k == caps.get(g)}


def _kept(routes: dict, timelines: dict, counts: dict, agent: str) -> tuple:
    """(how many steps `agent` keeps, its route, its timeline)."""
    return counts.get(agent, 0), routes.get(agent, []), timelines.get(agent, [])


def state_after(inst, plan, timelines: dict, counts: dict, horizon_s: float, agents_uav, agents_ugv,
                joined: dict | None = None) -> tuple:
    """(MissionState at the end of the committed prefixes, set of task ids visited by them).
    The mid-mission state rules (docs/PROBLEM.md section 3): a UAV whose last kept step is a
    recharge is full and free at its end; one that stopped at a visit keeps the battery it landed with.

    `joined`: agent -> time it joins (new agents start at the depot, free from max(join, H))."""
    full_j = rules_of(inst).full_j
    visited = {inst.depot}
    uavs, ugvs = {}, {}
    joined = joined or {}
    for u in agents_uav:
        k, steps, tl = _kept(plan.uavs, timelines, counts, u)
        if u in joined:
            uavs[u] = UavState(inst.depot, max(joined[u], horizon_s), full_j)
        elif k == 0:
            s0 = inst.uav_start(u)
            uavs[u] = UavState(s0.at, max(s0.ready_s, horizon_s), s0.battery_j)
        else:
            last, t = steps[k - 1], tl[k - 1]
            if last.action == RECHARGE:
                uavs[u] = UavState(last.point, max(t.end_s, horizon_s), full_j)
            else:
                idle = k == len(steps)
                uavs[u] = UavState(last.point, max(t.end_s, horizon_s) if idle else t.end_s, max(t.battery_j, 0.0))
    for g in agents_ugv:
        k, steps, tl = _kept(plan.ugvs, timelines, counts, g)
        if g in joined:
            ugvs[g] = UgvState(inst.task(inst.depot).road_node, max(joined[g], horizon_s))
        elif k == 0:
            s0 = inst.ugv_start(g)
            ugvs[g] = UgvState(s0.at_node, max(s0.ready_s, horizon_s))
        else:
            ugvs[g] = UgvState(inst.task(steps[k - 1].point).road_node, max(tl[k - 1].end_s, horizon_s))
    # the kept steps of every agent, those leaving the team too
    for a, steps in {**plan.uavs, **plan.ugvs}.items():
        for s in steps[:counts.get(a, 0)]:
            visited.add(s.point)
    return MissionState(horizon_s, frozenset(visited), uavs, ugvs), visited
