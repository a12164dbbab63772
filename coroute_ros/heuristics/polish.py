"""A local search after any planner: shorter missions from a finished, feasible plan.

The plan is read as the searches' one form (plan_forms.SearchPlan): sorties (per UAV: the tasks
flown, then the landing point and the UGV that recharges it there) and, per UGV, the order of its
recharges. A fast timer replays the simulator's rules on that form (a recharge starts when both the UAV has landed and the UGV has
driven there after its previous recharge; exact battery per sortie; deadlock = infeasible). The
moves keep the pairing of recharges and change what is flown:
- merge a sortie into the same UAV's next one (one recharge fewer; a landing point nothing else
  visits is flown over instead);
- relocate a task to its cheapest place in another sortie (any UAV, any UGV);
- land at another ground point (the UGV drives there instead);
- swap two consecutive recharges of a UGV, hand a recharge to another UGV, or let two recharges
  on two UGVs trade UGVs;
- swap two nearby tasks of different sorties, move two consecutive tasks together, and reverse
  stretches of a sortie (2-opt: a shorter flight never lands later, so that needs no timing).
First-improvement descent on (mission time, metres flown); optional perturbation rounds. Before
it, where every UAV recharges on one UGV, improve.py's group search (the bilevel heuristic's) runs
first: measured on DRL plans of U45G15 1-1, it finds more there (369.3 -> 358 min against 364).
The result counts only if the simulator finds it feasible and strictly faster.
"""
from __future__ import annotations

import dataclasses
import time
from collections import Counter

import numpy as np

from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.segment import SortieClock
from ..simulation.simulator import simulate
from .improve import _cheapest_insert, improve_groups, improves, searches_on
from .plan_forms import SearchPlan, groups_of, read_plan, write_plan

__all__ = ["PlanTimer", "polish", "read_plan", "write_plan", "SearchPlan"]

MAX_TARGETS = 6  # cheapest insertion places tried per relocated task


class PlanTimer:
    """(mission time, metres flown) of sorties + UGV recharge orders, or None when infeasible.

    A fast path of the simulator for this form: each sortie timed by the one sortie algebra
    (simulation/segment.py), each UGV's recharges in its order; test_search_timers.py holds it to
    `simulate` on random plans."""

    def __init__(self, inst: Instance):
        self.clock = clock = SortieClock(inst)
        self.rules = clock.rules
        self.fly, self.node_of = inst.flight_distances, inst.road_nodes
        self._node_of = self.node_of.tolist()
        self._drive = clock.rules.drive_s(inst.roads.distances).tolist()  # [node][node] seconds
        self.uav0 = {u: (inst.index(inst.uav_start(u).at), inst.uav_start(u).ready_s, inst.uav_start(u).battery_j)
                     for u in inst.team.uavs}
        self.ugv0 = {g: (inst.ugv_start(g).at_node, inst.ugv_start(g).ready_s) for g in inst.team.ugvs}
        self.t0 = inst.start_time()

    def evaluate(self, sorties: dict, orders: dict):
        drive, node_of, full = self._drive, self._node_of, self.clock.full_j
        metres, recharged = self.clock.metres, self.clock.recharged
        pos = {u: s[0] for u, s in self.uav0.items()}
        t = {u: s[1] for u, s in self.uav0.items()}
        bat = {u: s[2] for u, s in self.uav0.items()}
        gnode = {g: s[0] for g, s in self.ugv0.items()}
        gt = {g: s[1] for g, s in self.ugv0.items()}
        nxt = {u: 0 for u in sorties}
        ptr = {g: 0 for g in orders}
        left = sum(len(o) for o in orders.values())
        finish, flown = self.t0, 0.0
        while left:
            progressed = False
            for g, order in orders.items():
                while ptr[g] < len(order):
                    u, j = order[ptr[g]]
                    if nxt[u] != j:
                        break
                    tasks, land, _ = sorties[u][j]
                    d = metres(pos[u], tasks, land)
                    node = node_of[land]
                    end = recharged(t[u], bat[u], d, gt[g] + drive[gnode[g]][node])
                    if end is None:
                        return None
                    flown += d
                    pos[u], t[u], bat[u] = land, end, full
                    gnode[g], gt[g] = node, end
                    nxt[u] += 1
                    ptr[g] += 1
                    left -= 1
                    finish = max(finish, end)
                    progressed = True
            if not progressed:
                return None  # agents waiting on each other
        return finish, flown


class _Search:
    def __init__(self, inst: Instance, form: SearchPlan, rng):
        self.inst, self.timer, self.rng = inst, PlanTimer(inst), rng
        self.sorties, self.orders = sorties, orders = form.sorties, form.orders
        self.ground = inst.ground_indices
        self.always = {inst.index(inst.depot)} | (
            {inst.index(v) for v in inst.state.visited} | {inst.index(s.at) for s in inst.state.uavs.values()}
            if inst.state is not None else set())
        self.cur = self.timer.evaluate(sorties, orders)

    # ---- helpers --------------------------------------------------------------------------
    def _copy(self, sorties=None, orders=None):
        """Copies of the current (or the given) sorties and orders."""
        sorties = self.sorties if sorties is None else sorties
        orders = self.orders if orders is None else orders
        return ({u: [[list(t), l, g] for t, l, g in ss] for u, ss in sorties.items()},
                {g: list(o) for g, o in orders.items()})

    def _visits(self, sorties) -> Counter:
        c = Counter()
        for ss in sorties.values():
            for tasks, land, _ in ss:
                c.update(tasks)
                c[land] += 1
        return c

    def _start(self, sorties, u, j) -> int:
        return sorties[u][j - 1][1] if j > 0 else self.timer.uav0[u][0]

    def _spare(self) -> dict:
        """uav -> per sortie, the metres its battery has left at the landing."""
        clock, uav0 = self.timer.clock, self.timer.uav0
        return {u: clock.spares_m(uav0[u][0], uav0[u][2], [(tasks, land) for tasks, land, _ in ss])
                for u, ss in self.sorties.items()}

    def _insert_costs(self, sorties, u, j, task):
        tasks, land, _ = sorties[u][j]
        path = [self._start(sorties, u, j)] + tasks + [land]
        a, b = np.array(path[:-1]), np.array(path[1:])
        fly = self.timer.fly
        return fly[a, task] + fly[task, b] - fly[a, b]

    def _try(self, sorties, orders) -> bool:
        res = self.timer.evaluate(sorties, orders)
        if improves(res, self.cur):
            self.sorties, self.orders, self.cur = sorties, orders, res
            return True
        return False

    @staticmethod
    def _drop(sorties, orders, u, j):
        """Remove sortie j of u (and its recharge), renumbering u's later sorties."""
        del sorties[u][j]
        for h, order in orders.items():
            orders[h] = [(w, k - 1 if (w == u and k > j) else k) for w, k in order if not (w == u and k == j)]

    # ---- moves ----------------------------------------------------------------------------
    def merge(self) -> bool:
        visits = self._visits(self.sorties)
        for u, ss in self.sorties.items():
            for j in range(len(ss) - 1):
                sorties, orders = self._copy()
                tasks, land, _ = sorties[u][j]
                over = [land] if visits[land] == 1 and land not in self.always else []
                sorties[u][j + 1][0] = tasks + over + sorties[u][j + 1][0]
                self._drop(sorties, orders, u, j)
                if self._try(sorties, orders):
                    return True
        return False

    def _locate(self, task):
        for u, ss in self.sorties.items():
            for j, s in enumerate(ss):
                if task in s[0]:
                    return u, j, s[0].index(task)
        return None

    def relocate(self, deadline) -> bool:
        """One sweep over the tasks in random order, each moved to the first improving of its
        cheapest places elsewhere (a sweep keeps going after an improvement: restarting the
        descent after each one costs more than it finds)."""
        tasks = [t for ss in self.sorties.values() for s in ss for t in s[0]]
        visits = self._visits(self.sorties)
        spare = self._spare()
        improved = False
        for idx in self.rng.permutation(len(tasks)):
            if time.perf_counter() > deadline:
                break
            task = tasks[idx]
            u, j, i = self._locate(task)
            cands = []
            for u2, ss in self.sorties.items():
                for j2, s in enumerate(ss):
                    if (u2, j2) == (u, j):
                        continue
                    delta = self._insert_costs(self.sorties, u2, j2, task)
                    k = int(np.argmin(delta))
                    if delta[k] <= spare[u2][j2]:  # else the battery cannot take it: not worth timing
                        cands.append((float(delta[k]), u2, j2, k))
            cands.sort()
            for _, u2, j2, k in cands[:MAX_TARGETS]:
                sorties, orders = self._copy()
                del sorties[u][j][0][i]
                sorties[u2][j2][0].insert(k, task)
                options = [(sorties, orders)]
                src = sorties[u][j]
                if not src[0] and (visits[src[1]] > 1 or src[1] in self.always):
                    s2, o2 = self._copy(sorties, orders)
                    self._drop(s2, o2, u, j)
                    options.insert(0, (s2, o2))  # the emptied sortie goes, with its recharge
                if any(self._try(s, o) for s, o in options):
                    improved = True
                    visits, spare = self._visits(self.sorties), self._spare()
                    break
        return improved

    def move_landing(self, deadline) -> bool:
        visits = self._visits(self.sorties)
        for u, ss in self.sorties.items():
            for j in range(len(ss)):
                if time.perf_counter() > deadline:
                    return False
                old = ss[j][1]
                for p in self.ground:
                    if p == old:
                        continue
                    sorties, orders = self._copy()
                    for w in sorties.values():  # p is now visited by the landing
                        for s in w:
                            if p in s[0] and visits[p] == 1:
                                s[0].remove(p)
                    sorties[u][j][1] = p
                    if visits[old] == 1 and old not in self.always:
                        sorties[u][j][0] = _cheapest_insert(self.timer.fly, self._start(sorties, u, j),
                                                            sorties[u][j][0], p, old)
                    if self._try(sorties, orders):
                        return True
        return False

    def reorder(self) -> bool:
        """Swap two consecutive recharges of a UGV."""
        for g, order in self.orders.items():
            for i in range(len(order) - 1):
                sorties, orders = self._copy()
                o = orders[g]
                o[i], o[i + 1] = o[i + 1], o[i]
                if self._try(sorties, orders):
                    return True
        return False

    def _best_of(self, candidates, best=None):
        """(timing, sorties, orders) of the best improving candidate (sorties, orders), or `best` if
        none beats it (None: nothing improving yet)."""
        for sorties, orders in candidates:
            res = self.timer.evaluate(sorties, orders)
            if improves(res, self.cur) and (best is None or res < best[0]):
                best = (res, sorties, orders)
        return best

    def _take(self, best) -> bool:
        """Make `_best_of`'s result the current plan; False if there is none."""
        if best is None:
            return False
        self.cur, self.sorties, self.orders = best
        return True

    def reassign(self, deadline) -> bool:
        """Hand one recharge to another UGV, at the best place in its order."""
        if len(self.orders) < 2:
            return False
        for g, order in self.orders.items():
            for i in range(len(order)):
                if time.perf_counter() > deadline:
                    return False
                for g2, order2 in self.orders.items():
                    if g2 != g and self._take(self._best_of(self._handed_over(g, i, g2, k)
                                                            for k in range(len(order2) + 1))):
                        return True
        return False

    def _handed_over(self, g, i, g2, k):
        """Copies with the i-th recharge of UGV g moved to place k of UGV g2."""
        sorties, orders = self._copy()
        u, j = orders[g].pop(i)
        orders[g2].insert(k, (u, j))
        sorties[u][j][2] = g2
        return sorties, orders

    def swap_ugvs(self, deadline) -> bool:
        """Two recharges on two UGVs trade UGVs, each taking the other's place in its order (a UAV pair
        that swaps partners for a sortie; handing one over alone would make one UGV serve both)."""
        ugvs = list(self.orders)
        for a, g in enumerate(ugvs):
            for g2 in ugvs[a + 1:]:
                best = None
                for i in range(len(self.orders[g])):
                    if time.perf_counter() > deadline:
                        return False
                    best = self._best_of((self._traded(g, i, g2, k) for k in range(len(self.orders[g2]))), best)
                if self._take(best):
                    return True
        return False

    def _traded(self, g, i, g2, k):
        """Copies with the i-th recharge of UGV g and the k-th of UGV g2 trading UGVs and places."""
        sorties, orders = self._copy()
        (u, j), (u2, j2) = orders[g][i], orders[g2][k]
        orders[g][i], orders[g2][k] = (u2, j2), (u, j)
        sorties[u][j][2], sorties[u2][j2][2] = g2, g
        return sorties, orders

    def two_opt(self) -> bool:
        """Shorten sorties by reversing a stretch of their tasks (a shorter flight lands no later, so
        it can only help: no timing needed)."""
        fly = self.timer.fly
        improved = False
        for u, ss in self.sorties.items():
            for j, s in enumerate(ss):
                path = [self._start(self.sorties, u, j)] + s[0] + [s[1]]
                n = len(path)
                better = True
                while better:
                    better = False
                    for a in range(n - 3):
                        for b in range(a + 2, n - 1):
                            d = fly[path[a], path[b]] + fly[path[a + 1], path[b + 1]] - fly[path[a], path[a + 1]] \
                                - fly[path[b], path[b + 1]]
                            if d < -1e-6:
                                path[a + 1:b + 1] = path[a + 1:b + 1][::-1]
                                better = improved = True
                s[0][:] = path[1:-1]
        if improved:
            self.cur = self.timer.evaluate(self.sorties, self.orders)
        return improved

    def exchange(self, deadline, near: int = 5) -> bool:
        """Swap two tasks of different sorties (each with one of its nearest tasks)."""
        fly = self.timer.fly
        where = {t: (u, j, i) for u, ss in self.sorties.items() for j, s in enumerate(ss) for i, t in enumerate(s[0])}
        tasks = list(where)
        if len(tasks) < 2:
            return False
        arr = np.array(tasks)
        for a in self.rng.permutation(len(tasks)):
            if time.perf_counter() > deadline:
                return False
            t1 = tasks[a]
            u1, j1, i1 = where[t1]
            for t2 in arr[np.argsort(fly[t1, arr])[1:near + 1]].tolist():
                u2, j2, i2 = where[t2]
                if (u1, j1) == (u2, j2):
                    continue
                sorties, orders = self._copy()
                sorties[u1][j1][0][i1], sorties[u2][j2][0][i2] = t2, t1
                if self._try(sorties, orders):
                    return True
        return False

    def move_pair(self, deadline) -> bool:
        """Move two consecutive tasks together to the cheapest place in another sortie (either way round)."""
        fly = self.timer.fly
        pairs = [(u, j, i) for u, ss in self.sorties.items() for j, s in enumerate(ss) for i in range(len(s[0]) - 1)]
        for idx in self.rng.permutation(len(pairs)):
            if time.perf_counter() > deadline:
                return False
            u, j, i = pairs[idx]
            a, b = self.sorties[u][j][0][i:i + 2]
            cands = []
            for u2, ss in self.sorties.items():
                for j2, s in enumerate(ss):
                    if (u2, j2) == (u, j):
                        continue
                    path = [self._start(self.sorties, u2, j2)] + s[0] + [s[1]]
                    x, y = np.array(path[:-1]), np.array(path[1:])
                    for p, q in ((a, b), (b, a)):
                        delta = fly[x, p] + fly[p, q] + fly[q, y] - fly[x, y]
                        k = int(np.argmin(delta))
                        cands.append((float(delta[k]), u2, j2, k, p, q))
            cands.sort()
            for _, u2, j2, k, p, q in cands[:MAX_TARGETS]:
                sorties, orders = self._copy()
                del sorties[u][j][0][i:i + 2]
                sorties[u2][j2][0][k:k] = [p, q]
                if self._try(sorties, orders):
                    return True
        return False

    def descend(self, deadline):
        self.two_opt()
        while time.perf_counter() < deadline:
            if not (self.merge() or self.relocate(deadline) or self.move_landing(deadline) or self.reorder()
                    or self.reassign(deadline) or self.swap_ugvs(deadline) or self.exchange(deadline)
                    or self.move_pair(deadline)):
                break
            self.two_opt()

    def perturb(self, moves: int) -> bool:
        """A few random relocations that keep the plan feasible (may be worse)."""
        done = 0
        for _ in range(moves * 10):
            if done >= moves:
                break
            full = [(u, j) for u, ss in self.sorties.items() for j, s in enumerate(ss) if s[0]]
            every = [(u, j) for u, ss in self.sorties.items() for j in range(len(ss))]
            if not full or len(every) < 2:
                return False
            u, j = full[int(self.rng.integers(len(full)))]
            u2, j2 = every[int(self.rng.integers(len(every)))]
            sorties, orders = self._copy()
            task = sorties[u][j][0].pop(int(self.rng.integers(len(sorties[u][j][0]))))
            tasks, land, _ = sorties[u2][j2]
            sorties[u2][j2][0] = _cheapest_insert(self.timer.fly, self._start(sorties, u2, j2), tasks, land, task)
            res = self.timer.evaluate(sorties, orders)
            if res is not None:
                self.sorties, self.orders, self.cur = sorties, orders, res
                done += 1
        return done > 0


def polish(inst: Instance, plan: Plan, deadline: float, seed: int = 0, rounds: int | None = None,
           patience: int | None = None) -> Plan | None:
    """A strictly faster feasible plan found by `deadline` (perf_counter), or None (also when `plan`
    itself is infeasible: the simulator times the starting point). Each stage descends, then
    perturbs and descends again until its deadline, or `rounds` times: first improve.py's group
    search where it applies (half the time), then the search over sorties. With `patience`, a stage
    also stops after that many perturbations in a row without a better plan (a converged search
    need not use all of its time)."""
    start = simulate(inst, plan)
    if not start.feasible:
        return None
    plan = dataclasses.replace(plan, mission_time_s=start.mission_time_s)
    now = time.perf_counter()
    grouped = _polish_by_groups(inst, plan, now + 0.5 * max(0.0, deadline - now), seed, rounds, patience)
    last = _polish_sorties(inst, grouped or plan, deadline, seed, rounds, patience)
    return last or grouped


def _polish_sorties(inst: Instance, plan: Plan, deadline: float, seed: int, rounds, patience=None) -> Plan | None:
    form = read_plan(inst, plan)
    if form is None:
        return None
    search = _Search(inst, form, np.random.default_rng(seed))
    if search.cur is None:
        return None
    search.descend(deadline)
    best = (search.cur, search._copy())
    done = idle = 0
    while searches_on(deadline, rounds, done, patience, idle):
        done += 1
        idle += 1
        search.sorties, search.orders = search._copy(*best[1])  # the perturbation must not touch the best
        search.cur = best[0]
        if not search.perturb(int(search.rng.integers(2, 5))):
            continue
        search.descend(deadline)
        if improves(search.cur, best[0]):
            best = (search.cur, search._copy())
            idle = 0
    sorties, orders = best[1]
    new = write_plan(inst, SearchPlan(sorties, orders), plan.planner)
    r = simulate(inst, new)
    if r.feasible and r.mission_time_s < plan.mission_time_s - 1e-6:
        new.mission_time_s = r.mission_time_s
        return new
    return None



def _polish_by_groups(inst: Instance, plan: Plan, deadline: float, seed: int, rounds, patience=None) -> Plan | None:
    """improve.py's search (the bilevel heuristic's) when every UAV recharges on one UGV: it also
    re-times each stop's recharges first come, first served and shifts sorties between stops."""
    if inst.state is not None:
        return None  # mid-mission starts may be airborne: improve.py's timer assumes they are not
    form = read_plan(inst, plan)
    groups = None if form is None else groups_of(form.sorties)
    if not groups:
        return None
    form = improve_groups(inst, form, groups, deadline, np.random.default_rng(seed), rounds=rounds, patience=patience)
    new = write_plan(inst, form, plan.planner)
    r = simulate(inst, new)
    if r.feasible and r.mission_time_s < plan.mission_time_s - 1e-6:
        new.mission_time_s = r.mission_time_s
        return new
    return None
