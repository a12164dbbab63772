"""Order-and-split search for one UAV with one UGV: the best sorties for a visiting order, by a
dynamic program, and a local search over the order.

With one UAV and one UGV, after every recharge both vehicles stand at the same ground point with a
full battery, so a plan is a visiting order of the open tasks cut into sorties, each ending with a
recharge at some ground point. For a fixed order, `split` finds the cuts and landing points that
finish first: state (tasks done, ground point) -> the earliest end of the recharge there, one
relaxation per sortie (both vehicles leave together; the recharge starts at the later of the
UAV's landing and the UGV's arrival by road; `Rules.recharge_ends`), plus sorties that fly
nothing new (a relocation). The first sortie leaves from the start state (a mid-mission UAV may be
airborne and partly drained, the UGV anywhere on the roads).

`resplit` searches orders (relocate a task, reverse a stretch) with `split` as the evaluator, a
batch of neighbours per call (`split_many`), with kicks at local optima, until a deadline, from
the order of a finished plan; it returns a better plan checked by the simulator (through the
searches' one plan form, `to_form`), or None. This is the move the sortie-level polish lacks: it
changes every cut and landing at once (the learned policy's misses on small instances are mostly
a greedy first sortie that leaves a costly last one)."""
from __future__ import annotations

import random
import time

import numpy as np

from ..problem.instance import Instance
from ..simulation.plan import Plan
from ..simulation.segment import SortieClock
from ..simulation.simulator import simulate
from .plan_forms import SearchPlan, timed_plan

INF = float("inf")


class OneTeamSplitter:
    """`split(order)` for an instance with one UAV and one UGV (order: task indices)."""

    def __init__(self, inst: Instance):
        if len(inst.team.uavs) != 1 or len(inst.team.ugvs) != 1:
            raise ValueError("the split search needs one UAV and one UGV")
        self.inst = inst
        self.clock = SortieClock(inst)  # each sortie's landing, battery and recharge end
        self.rules = rules = self.clock.rules
        self.fly = inst.flight_distances
        self.ground = inst.ground_indices  # [G] task indices
        rn = inst.road_nodes
        road = inst.roads.distances
        self.drive = rules.drive_s(road[np.ix_(rn[self.ground], rn[self.ground])])  # [G, G] s
        self.uav, self.ugv = inst.team.uavs[0], inst.team.ugvs[0]
        u0, g0 = inst.uav_start(self.uav), inst.ugv_start(self.ugv)
        self.start_at, self.start_t, self.start_battery = inst.index(u0.at), u0.ready_s, u0.battery_j
        self.ugv_t0 = g0.ready_s
        self.ugv_drive0 = rules.drive_s(road[g0.at_node, rn[self.ground]])  # [G] s from the UGV's start
        self.max_m = rules.usable_range_m  # metres a full battery flies keeping the reserve
        # relocation sorties (ground point to ground point, nothing new flown): the same for every row
        hop_m = inst.flight_distances[np.ix_(self.ground, self.ground)]
        self.hop_s, self.hop_left = self.clock.landing(0.0, rules.full_j, hop_m)
        self.hop_ok = self.clock.kept(self.hop_left)

    def split(self, order: list):
        """(mission end, sorties [(tasks, landing task index)]) of the best cut of `order`, or (inf, None)."""
        costs, backs = self.split_many(np.asarray([order], dtype=np.int64), with_back=True)
        if not np.isfinite(costs[0]):
            return INF, None
        return float(costs[0]), self._sorties(order, backs, 0)

    def split_many(self, orders: np.ndarray, with_back: bool = False):
        """Mission ends [K] of the best cuts of K orders of one length ([K, m] task indices).

        best[k, j, q]: the earliest end of a recharge at ground point q with orders[k, :j] flown;
        one vectorised relaxation per sortie start i covers every order, sortie end j and landing q
        at once (the searches evaluate a whole neighbourhood in one call)."""
        c, fly, ground = self.clock, self.fly, self.ground
        K, m = orders.shape
        G = len(ground)
        full = c.full_j
        legs = fly[orders[:, :-1], orders[:, 1:]] if m > 1 else np.zeros((K, 0))
        cum = np.concatenate([np.zeros((K, 1)), np.cumsum(legs, 1)], 1)  # [K, m]: metres order[0] -> order[k]
        to_ground = fly[orders][:, :, ground] if m else np.zeros((K, 0, G))  # [K, m, G]
        best = np.full((K, m + 1, G), INF)
        back_i = np.zeros((K, m + 1, G), dtype=np.int64) if with_back else None
        back_p = np.full((K, m + 1, G), -1, dtype=np.int64) if with_back else None  # -1: the start state
        # the first sortie, from the start state, through orders[:, :j] (j = 0: straight to a landing)
        metres = np.empty((K, m + 1, G))
        metres[:, 0] = fly[self.start_at, ground]
        if m:
            metres[:, 1:] = (fly[self.start_at, orders[:, 0]][:, None] + cum)[:, :, None] + to_ground
        landing, left = c.landing(self.start_t, self.start_battery, metres)
        best[:] = np.where(c.kept(left), c.recharge_ends(landing, self.ugv_t0 + self.ugv_drive0, left), INF)
        for i in range(m + 1):
            self._relocate(best, back_i, back_p, i)
            if i == m:
                break
            t = best[:, i]  # [K, P]
            if not np.isfinite(t).any():
                continue
            span = cum[:, i + 1:] - cum[:, i:i + 1] if i + 1 <= m else np.zeros((K, 0))  # [K, J] order[i] -> order[j-1]
            span = np.concatenate([np.zeros((K, 1)), span], 1)[:, :m - i]  # j = i+1 .. m
            j_max = int((span <= self.max_m).sum(1).max())
            if j_max == 0:
                continue
            span = span[:, :j_max]
            # [K, P, J, Q]: from landing p through orders[:, i:j] to landing q
            metres = (fly[ground][:, orders[:, i]].T[:, :, None, None] + span[:, None, :, None]
                      + to_ground[:, i:i + j_max][:, None, :, :])
            landing, left = c.landing(t[:, :, None, None], full, metres)
            arrival = t[:, :, None, None] + self.drive[None, :, None, :]
            ends = np.where(c.kept(left), c.recharge_ends(landing, arrival, left), INF)
            p_best = ends.argmin(1)  # [K, J, Q]
            col = np.take_along_axis(ends, p_best[:, None], 1)[:, 0]
            target = best[:, i + 1:i + 1 + j_max]
            better = col < target
            if better.any():
                best[:, i + 1:i + 1 + j_max] = np.where(better, col, target)
                if with_back:
                    back_i[:, i + 1:i + 1 + j_max][better] = i
                    back_p[:, i + 1:i + 1 + j_max][better] = p_best[better]
        costs = best[:, m].min(1)
        return (costs, (best, back_i, back_p)) if with_back else costs

    def _relocate(self, best, back_i, back_p, j):
        """Sorties that fly nothing new: p -> q with a recharge at q (two rounds; rarely useful)."""
        for _ in range(2):
            t = best[:, j]  # [K, P]
            ends = self.clock.recharge_ends(t[:, :, None] + self.hop_s, t[:, :, None] + self.drive, self.hop_left)
            ends = np.where(self.hop_ok, ends, INF)
            p_best = ends.argmin(1)  # [K, Q]
            col = np.take_along_axis(ends, p_best[:, None], 1)[:, 0]
            better = col < t - 1e-9
            if not better.any():
                return
            best[:, j] = np.where(better, col, t)
            if back_i is not None:
                back_i[:, j][better] = j
                back_p[:, j][better] = p_best[better]

    def _sorties(self, order, backs, k):
        best, back_i, back_p = backs
        m = len(order)
        q = int(best[k, m].argmin())
        sorties, j = [], m
        while True:
            i, p = int(back_i[k, j, q]), int(back_p[k, j, q])
            sorties.append(([order[t] for t in range(i, j)], int(self.ground[q])))
            if p < 0:
                break
            j, q = i, p
        return sorties[::-1]

    def to_form(self, sorties: list) -> SearchPlan:
        """The sorties [(tasks, landing)] as the searches' one plan form."""
        return SearchPlan({self.uav: [[list(tasks), landing, self.ugv] for tasks, landing in sorties]},
                          {self.ugv: [(self.uav, j) for j in range(len(sorties))]})


def uav_orders(inst: Instance, plan: Plan) -> dict:
    """uav -> open task indices in the order it first reaches them (visits and landings); each
    open task once, with the first UAV (in team order) that reaches it; tasks no UAV reaches go
    to the first UAV, at the end."""
    seen = {inst.index(t) for t in inst.start_visited()}
    out = {}
    for u in inst.team.uavs:
        order = []
        for s in plan.uavs.get(u, []):
            k = inst.index(s.point)
            if k not in seen:
                seen.add(k)
                order.append(k)
        out[u] = order
    out[inst.team.uavs[0]] += [k for k in range(len(inst.tasks)) if k not in seen]
    return out


def applies(inst: Instance) -> bool:
    """One UAV with one UGV, neither lost (a lost agent's route is fixed: model.py)."""
    return len(inst.team.uavs) == 1 and len(inst.team.ugvs) == 1 and not inst.team.failed


BATCH_CELLS = 64_000  # orders x landings^2 x sortie ends per batched relaxation: keeps each call short


def resplit(inst: Instance, plan: Plan, deadline: float, seed: int = 0, patience: int = 100) -> Plan | None:
    """A better plan than a feasible `plan` by the order-and-split search, checked by the
    simulator, or None.

    Each round evaluates the order's neighbours (`_neighbours`) in batched splits and moves to the
    best improving one; at a local optimum, a kick (two random relocations of the best order) and
    another descent, until the deadline or `patience` kicks in a row without a new best."""
    if not applies(inst):
        return None
    base = simulate(inst, plan)
    if not base.feasible:  # a search improves plans; judging proposals is the contract's (planners/contract.py)
        return None
    splitter = OneTeamSplitter(inst)
    order = uav_orders(inst, plan)[splitter.uav]
    if not order:
        return None
    rng = random.Random(seed)
    batch = max(4, min(256, BATCH_CELLS // (len(splitter.ground) ** 2 * 8)))
    cur, cur_cost = order, splitter.split(order)[0]
    best_order, best_cost = cur, cur_cost
    idle = 0
    while time.perf_counter() < deadline and idle <= patience:
        cands = _neighbours(cur)
        found = None
        for start in range(0, len(cands), batch):
            if time.perf_counter() >= deadline:
                break
            chunk = cands[start:start + batch]
            costs = splitter.split_many(chunk)
            k = int(costs.argmin())
            if costs[k] < cur_cost - 1e-6 and (found is None or costs[k] < found[1]):
                found = (chunk[k].tolist(), float(costs[k]))
            if found is not None:
                break  # the best of this batch: cheap neighbours (short shifts) come first
        if found is not None:
            cur, cur_cost = found
            if cur_cost < best_cost - 1e-6:
                best_order, best_cost, idle = cur, cur_cost, 0
            continue
        idle += 1
        cur = _kick(best_order, rng)  # local optimum: restart near the best order
        cur_cost = splitter.split(cur)[0]
    cost, sorties = splitter.split(best_order)
    if sorties is None:
        return None
    out = timed_plan(inst, splitter.to_form(sorties), plan.planner or {})
    return out if out is not None and out.mission_time_s < base.mission_time_s - 1e-6 else None


def _kick(order: list, rng, moves: int = 2) -> list:
    out = list(order)
    for _ in range(min(moves, len(out))):
        k = out.pop(rng.randrange(len(out)))
        out.insert(rng.randrange(len(out) + 1), k)
    return out


def _neighbours(order: list) -> np.ndarray:
    """[K, m] orders one move away: relocations of one task (shortest shifts first), then 2-opt
    reversals of a stretch (shortest first)."""
    m = len(order)
    o = np.asarray(order, dtype=np.int64)
    out = []
    for shift in range(1, m):
        for a in range(m):
            for b in (a + shift, a - shift):
                if 0 <= b < m:
                    cand = np.delete(o, a)
                    out.append(np.insert(cand, b, o[a]))
    for length in range(3, m + 1):
        for a in range(0, m - length + 1):
            cand = o.copy()
            cand[a:a + length] = o[a:a + length][::-1]
            out.append(cand)
    return np.array(out, dtype=np.int64).reshape(-1, m)
