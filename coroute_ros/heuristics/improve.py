"""A plan-level local search after the bilevel construction (our addition to the paper).

The bilevel solution keeps its structure: per UGV the ordered refuel stops, per stop the sorties of
each UAV, every sortie ending with a recharge at that stop. The search moves single tasks between
any two sorties of the same UGV group (also across subproblems, so UAVs may span them), drops
sorties left empty (one recharge fewer) and hands whole sorties to another UAV at the same stop.
Each candidate is timed by a fast replay of the simulator's rules for that group (UGV waits, UAV
waits, one recharge at a time, exact battery; simulation/rules.py's constants and `Rules.recharge`,
held to `simulate` by test_search_timers.py); a move is kept when the group's finish time drops
(or stays and the flown distance drops). Groups never share agents, so they are timed apart.

The search reads and returns the searches' one plan form (plan_forms.SearchPlan): `improve_groups`
indexes each group's recharges by stop (consecutive recharges at one point are one stop; per stop
each UAV's sorties ending there; which stops must keep a landing), searches that index, and writes
the group back into the form in the order GroupTimer serves it.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..simulation.segment import SortieClock
from .plan_forms import SearchPlan, start_builder
from .search.engine import improves, searches_on

class GroupTimer:
    """(finish, flown metres) of one UGV's group from the state of PlanBuilder `b0` (the form's
    fixed recharges flown), its stops' recharges timed first come, first served, each sortie by the
    one sortie algebra (simulation/segment.py)."""

    def __init__(self, inst, b0, ugv, uavs):
        self.clock = clock = SortieClock(inst)
        self.rules = clock.rules
        self.fly = inst.flight_distances
        self._node_of = inst.road_nodes.tolist()
        self._drive = clock.rules.drive_s(inst.roads.distances).tolist()  # [node][node] seconds
        self.full = clock.full_j
        self.uavs = list(uavs)
        self.start_uav = {u: (b0.uavs[u].pos, b0.uavs[u].t, b0.uavs[u].battery) for u in uavs}
        self.start_ugv = (b0.ugvs[ugv].node, b0.ugvs[ugv].t)
        self.t0 = b0.inst.start_time()
        self.ground_points = inst.ground_indices

    def evaluate(self, seqs, routes, required, served=None):
        """(finish time, flown metres) of the group, or None when a battery runs dry or a stop that
        must be visited gets no recharge. `served` (a list) receives (uav, stop) per recharge in
        the order the UGV serves them (each stop first come, first served)."""
        metres, recharged, speed = self.clock.metres, self.clock.recharged, self.clock.speed
        U = {u: list(self.start_uav[u]) for u in self.uavs}
        gnode, gt = self.start_ugv
        flown = 0.0
        for k, dest in enumerate(seqs):
            pending = {u: list(r) for u, r in zip(self.uavs, routes[k]) if r}
            if required[k] and not pending:
                return None
            dnode = self._node_of[dest]
            while pending:
                best = None
                for u, sorties in pending.items():
                    d = metres(U[u][0], sorties[0], dest)
                    t = U[u][1] + d / speed
                    if best is None or t < best[0] - 1e-12 or (abs(t - best[0]) <= 1e-12 and u < best[1]):
                        best = (t, u, d)
                _, u, d = best
                pending[u].pop(0)
                if not pending[u]:
                    del pending[u]
                end = recharged(U[u][1], U[u][2], d, gt + self._drive[gnode][dnode])
                if end is None:
                    return None
                flown += d
                if served is not None:
                    served.append((u, k))
                gnode, gt = dnode, end
                U[u] = [dest, gt, self.full]
        finish = max([self.t0, gt] + [x[1] for x in U.values()])
        return finish, flown


def improve_groups(inst, form: SearchPlan, groups: dict, deadline: float, rng: np.random.Generator,
                   rounds: int | None = None, critical_first: bool = False,
                   patience: int | None = None) -> SearchPlan:
    """improve_group on every UGV group {ugv: [uavs]} of `form` (every UAV recharging on its group's
    UGV only), each with an equal share of the time left, or (`critical_first`, the bilevel
    heuristic's choice) the group that finishes last first, with half as much again. Returns a new
    SearchPlan; a group the timer refuses from the start is left as it was."""
    start = start_builder(inst, form)
    seen = {inst.index(t) for t in inst.start_visited()}
    seen |= {form.sorties[u][j][1] for g, n in form.fixed.items() for u, j in form.orders[g][:n]}
    timers = {g: GroupTimer(inst, start, g, uavs) for g, uavs in groups.items()}
    parts = {g: _stops(form, g, uavs, seen) for g, uavs in groups.items()}
    order = list(groups)
    if critical_first:
        finish = {g: (timers[g].evaluate(parts[g]["seqs"], parts[g]["routes"], parts[g]["required"]) or (math.inf,))[0]
                  for g in groups}
        order = sorted(groups, key=lambda g: -finish[g])
    for i, g in enumerate(order):
        now = time.perf_counter()
        share = max(0.0, deadline - now) / (len(order) - i)
        if critical_first:
            slot = min(now + share * (1.5 if i == 0 and len(order) > 1 else 1.0), deadline)
        else:
            slot = now + share
        improve_group(timers[g], parts[g], slot, rng, rounds=rounds, patience=patience)
    out = form.copy()
    for g, uavs in groups.items():
        _write_group(out, g, uavs, timers[g], parts[g])
    return out


def _stops(form: SearchPlan, g, uavs, seen) -> dict:
    """The search's index of one group: its stops in order ("seqs"; consecutive recharges at one
    point are one stop), per stop each UAV's sorties ending there ("routes"), and which stops must
    keep a landing ("required": the first landing at a point nothing else visits, nor was visited
    before: `seen`)."""
    seqs, routes = [], []
    for u, j in form.orders[g][form.fixed.get(g, 0):]:
        tasks, land, _ = form.sorties[u][j]
        if not seqs or seqs[-1] != land:
            seqs.append(land)
            routes.append([[] for _ in uavs])
        routes[-1][uavs.index(u)].append(list(tasks))
    flown = {t for rk in routes for r in rk for s in r for t in s}
    seen, required = set(seen), []
    for p in seqs:
        required.append(p not in flown and p not in seen)
        seen.add(p)
    return {"seqs": seqs, "routes": routes, "required": required}


def _write_group(form: SearchPlan, g, uavs, timer: GroupTimer, part: dict) -> None:
    """Put a group's searched stops back into `form` (in place): each UAV's sorties after its fixed
    ones, the UGV's recharges after its fixed ones in the order the timer serves them."""
    served = []
    if timer.evaluate(part["seqs"], part["routes"], part["required"], served) is None:
        return
    prefix = form.orders[g][:form.fixed.get(g, 0)]
    count = {u: 0 for u in uavs}
    for u, j in prefix:
        count[u] = max(count[u], j + 1)
    seqs = part["seqs"]
    for ui, u in enumerate(uavs):
        form.sorties[u] = form.sorties[u][:count[u]] + [[list(s), seqs[k], g] for k in range(len(seqs))
                                                        for s in part["routes"][k][ui]]
    order = list(prefix)
    for u, _ in served:
        order.append((u, count[u]))
        count[u] += 1
    form.orders[g] = order


def _starts(timer, seqs, routes):
    """Position each sortie starts from (the previous recharge point of its UAV)."""
    pos = {u: timer.start_uav[u][0] for u in timer.uavs}
    out = {}
    for k, dest in enumerate(seqs):
        for ui, u in enumerate(timer.uavs):
            for si, _ in enumerate(routes[k][ui]):
                out[k, ui, si] = pos[u]
                pos[u] = dest
    return out


def _spare(timer, seqs, routes, sorties) -> dict:
    """(stop, uav, sortie) -> metres the battery has left at its landing."""
    mine = {}
    for key in sorties:  # in flight order per UAV
        mine.setdefault(key[1], []).append(key)
    out = {}
    for ui, keys in mine.items():
        u = timer.uavs[ui]
        spare = timer.clock.spares_m(timer.start_uav[u][0], timer.start_uav[u][2],
                                     [(routes[k][ui][si], seqs[k]) for k, _, si in keys])
        out.update(zip(keys, spare))
    return out


def _copy(routes):
    return [[[list(s) for s in r] for r in rk] for rk in routes]


def improve_group(timer: GroupTimer, sol_g: dict, deadline: float, rng: np.random.Generator,
                  max_targets: int = 6, rounds: int | None = None, patience: int | None = None) -> tuple:
    """Iterated local search on one group's {"seqs", "routes", "required"} in place: descend, then
    until the deadline perturb the best (a few random task moves) and descend again, keeping the
    better (`rounds`: at most that many perturbations; then the result does not depend on the
    machine's speed unless the deadline cuts it; `patience`: stop after that many in a row without a
    better result). Returns (finish before, finish after)."""
    seqs, required = sol_g["seqs"], sol_g["required"]
    first = timer.evaluate(seqs, sol_g["routes"], required)
    if first is None:
        return None, None
    best = _descend(timer, seqs, sol_g["routes"], required, deadline, rng, max_targets)
    best_routes, best_seqs, best_required = _copy(sol_g["routes"]), list(seqs), list(required)
    done = idle = 0
    while searches_on(deadline, rounds, done, patience, idle):
        done += 1
        idle += 1
        routes = _copy(best_routes)
        seqs[:], required[:] = best_seqs, best_required  # the stop moves change both in place
        if not _perturb(timer, seqs, routes, required, rng, moves=int(rng.integers(2, 5))):
            continue
        res = _descend(timer, seqs, routes, required, deadline, rng, max_targets)
        if improves(res, best):
            best, best_routes, best_seqs, best_required = res, routes, list(seqs), list(required)
            idle = 0
    sol_g["routes"][:] = best_routes
    seqs[:], required[:] = best_seqs, best_required
    return first, best


def _perturb(timer, seqs, routes, required, rng, moves: int) -> bool:
    """Move a few random tasks to random sorties (cheapest position), keeping feasibility."""
    fly = timer.fly
    done = 0
    for _ in range(moves * 10):
        if done >= moves:
            break
        sorties = [(k, ui, si) for k in range(len(seqs)) for ui in range(len(timer.uavs))
                   for si in range(len(routes[k][ui]))]
        full = [x for x in sorties if routes[x[0]][x[1]][x[2]]]
        if not full or len(sorties) < 2:
            return False
        k, ui, si = full[int(rng.integers(len(full)))]
        pi = int(rng.integers(len(routes[k][ui][si])))
        k2, ui2, si2 = sorties[int(rng.integers(len(sorties)))]
        trial = _copy(routes)
        task = trial[k][ui][si].pop(pi)
        starts = _starts(timer, seqs, trial)
        trial[k2][ui2][si2] = _cheapest_insert(fly, starts[k2, ui2, si2], trial[k2][ui2][si2], seqs[k2], task)
        if timer.evaluate(seqs, trial, required) is not None:
            routes[:] = trial
            done += 1
    return done > 0


def _descend(timer, seqs, routes, required, deadline, rng, max_targets):
    """First-improvement descent in place; returns the final (finish, flown)."""
    cur = timer.evaluate(seqs, routes, required)
    fly = timer.fly

    def copy_routes():
        return _copy(routes)

    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        starts = _starts(timer, seqs, routes)
        sorties = [(k, ui, si) for k in range(len(seqs)) for ui in range(len(timer.uavs))
                   for si in range(len(routes[k][ui]))]
        # 1) drop empty sorties
        for (k, ui, si) in sorties:
            if not routes[k][ui][si]:
                trial = copy_routes()
                del trial[k][ui][si]
                res = timer.evaluate(seqs, trial, required)
                if improves(res, cur):
                    routes[:], cur, improved = trial, res, True
                    break
        if improved:
            continue
        # 2) relocate one task to its best place in another (or the same) sortie
        spare = _spare(timer, seqs, routes, sorties)
        items = [(k, ui, si, pi) for (k, ui, si) in sorties for pi in range(len(routes[k][ui][si]))]
        order = rng.permutation(len(items))
        for idx in order:
            if time.perf_counter() > deadline:
                break
            k, ui, si, pi = items[idx]
            task = routes[k][ui][si][pi]
            cands = []
            for (k2, ui2, si2) in sorties:
                seq = routes[k2][ui2][si2]
                if (k2, ui2, si2) == (k, ui, si):
                    seq = seq[:pi] + seq[pi + 1:]
                path = [starts[k2, ui2, si2]] + seq + [seqs[k2]]
                a, bb = np.array(path[:-1]), np.array(path[1:])
                delta = fly[a, task] + fly[task, bb] - fly[a, bb]
                j = int(np.argmin(delta))
                if (k2, ui2, si2) == (k, ui, si) or delta[j] <= spare[k2, ui2, si2]:  # else the battery cannot
                    cands.append((float(delta[j]), k2, ui2, si2, j))
            cands.sort()
            for _, k2, ui2, si2, j in cands[:max_targets]:
                if (k2, ui2, si2) == (k, ui, si) and j == pi:
                    continue
                trial = copy_routes()
                src = trial[k][ui][si]
                del src[pi]
                trial[k2][ui2][si2].insert(j, task)
                options = [trial]
                if not src:
                    dropped = [[[list(x) for x in r] for r in rk] for rk in trial]
                    del dropped[k][ui][si]
                    options.insert(0, dropped)
                for t_routes in options:
                    res = timer.evaluate(seqs, t_routes, required)
                    if improves(res, cur):
                        routes[:], cur, improved = t_routes, res, True
                        break
                if improved:
                    break
            if improved:
                break
        if improved:
            continue
        # 3) give a whole sortie to another UAV at the same stop
        if len(timer.uavs) > 1:
            for (k, ui, si) in sorties:
                for ui2 in range(len(timer.uavs)):
                    if ui2 == ui:
                        continue
                    for where in (0, len(routes[k][ui2])):
                        trial = copy_routes()
                        s = trial[k][ui].pop(si)
                        trial[k][ui2].insert(where, s)
                        res = timer.evaluate(seqs, trial, required)
                        if improves(res, cur):
                            routes[:], cur, improved = trial, res, True
                            break
                    if improved:
                        break
                if improved:
                    break
        if improved:
            continue
        # 4) let a sortie end at the neighbouring stop instead (it then spans two subproblems)
        for (k, ui, si) in sorties:
            for k2, where in ((k + 1, 0), (k - 1, None)):
                if not 0 <= k2 < len(seqs):
                    continue
                trial = copy_routes()
                s = trial[k][ui].pop(si)
                trial[k2][ui].insert(len(trial[k2][ui]) if where is None else where, s)
                res = timer.evaluate(seqs, trial, required)
                if improves(res, cur):
                    routes[:], cur, improved = trial, res, True
                    break
            if improved:
                break
        if improved:
            continue
        # 5) merge a sortie into the same UAV's next one (one recharge fewer); if that leaves a stop
        # that must be visited empty, its point is flown over instead
        res = _merge_sorties(timer, seqs, routes, required, cur)
        if res is not None:
            cur, improved = res, True
            continue
        # 6) land at another ground point instead (the old one, if it must be visited, is flown over)
        res = _move_stop(timer, seqs, routes, required, cur, deadline)
        if res is not None:
            cur, improved = res, True
    return cur


def _cheapest_insert(fly, start, seq, dest, j) -> list:
    path = [start] + seq + [dest]
    a, b = np.array(path[:-1]), np.array(path[1:])
    i = int(np.argmin(fly[a, j] + fly[j, b] - fly[a, b]))
    return seq[:i] + [j] + seq[i:]


def _merge_sorties(timer, seqs, routes, required, cur):
    """First improving merge of consecutive sorties of one UAV, applied in place; its result or None."""
    for ui in range(len(timer.uavs)):
        mine = [(k, si) for k in range(len(seqs)) for si in range(len(routes[k][ui]))]
        for (k1, s1), (k2, s2) in zip(mine, mine[1:]):
            trial = _copy(routes)
            first = trial[k1][ui].pop(s1)
            if k2 == k1:
                s2 -= 1
            req = list(required)
            over = []
            if not any(trial[k1]) and required[k1]:
                over, req[k1] = [seqs[k1]], False
            trial[k2][ui][s2] = first + over + trial[k2][ui][s2]
            res = timer.evaluate(seqs, trial, req)
            if improves(res, cur):
                routes[:], required[:] = trial, req
                return res
    return None


def _move_stop(timer, seqs, routes, required, cur, deadline):
    """First improving change of one stop's point to another ground point, applied in place."""
    ground = timer.ground_points
    starts = _starts(timer, seqs, routes)
    for k in range(len(seqs)):
        if time.perf_counter() > deadline:
            return None
        landing = [(ui, si) for ui in range(len(timer.uavs)) for si in range(len(routes[k][ui]))]
        if not landing:
            continue
        for p in ground:
            if p == seqs[k]:
                continue
            trial = _copy(routes)
            for rk in trial:  # p is now visited by the landing: no need to fly over it
                for r in rk:
                    for sortie in r:
                        if p in sortie:
                            sortie.remove(p)
            if required[k]:
                ui, si = landing[0]
                trial[k][ui][si] = _cheapest_insert(timer.fly, starts[k, ui, si], trial[k][ui][si], p, seqs[k])
            t_seqs = list(seqs)
            t_seqs[k] = p
            req = list(required)
            req[k] = True
            res = timer.evaluate(t_seqs, trial, req)
            if improves(res, cur):
                routes[:], seqs[:], required[:] = trial, t_seqs, req
                return res
    return None
