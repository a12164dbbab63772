"""PlanTimer: a SearchPlan's (mission time, metres flown), its recharge orders fixed, and what its
sorties mean to the moves (the same questions GroupTimer answers for a stop plan)."""
from __future__ import annotations

from ...problem.instance import Instance
from ...simulation.segment import SortieClock
from .edits import drop_sortie, visits


class SortieTimer:
    """What both timers hold: the sortie algebra, the flight and road tables, and where each UAV
    starts: uav -> (point, free from, battery)."""

    def __init__(self, inst: Instance, uav_starts: dict):
        self.clock = clock = SortieClock(inst)
        self.rules = clock.rules
        self.fly, self.ground = inst.flight_distances, inst.ground_indices
        self._node_of = inst.road_nodes.tolist()
        self._drive = clock.rules.drive_s(inst.roads.distances).tolist()  # [node][node] seconds
        self.uav0 = uav_starts
        self.t0 = inst.start_time()

    def start_of(self, u) -> int:
        return self.uav0[u][0]

    def start_battery(self, u) -> float:
        return self.uav0[u][2]


class PlanTimer(SortieTimer):
    """(mission time, metres flown) of a SearchPlan, or None when infeasible.

    A fast path of the simulator for this form: each sortie timed by the one sortie algebra
    (simulation/segment.py), each UGV's recharges in its order; test_search_timers.py holds it to
    `simulate` on random plans."""

    def __init__(self, inst: Instance):
        super().__init__(inst, {u: (inst.index(inst.uav_start(u).at), inst.uav_start(u).ready_s,
                                    inst.uav_start(u).battery_j) for u in inst.team.uavs})
        self.ugv0 = {g: (inst.ugv_start(g).at_node, inst.ugv_start(g).ready_s) for g in inst.team.ugvs}
        # UAVs in the air or partly drained at the start must end on a UGV (the simulator's final_recharge)
        self.must_land = [u for u, (at, _, battery) in self.uav0.items()
                          if self.rules.must_land_at_start(bool(inst.is_ground[at]), battery)]

    def evaluate(self, plan):
        sorties, orders = plan.sorties, plan.orders
        if any(not sorties[u] for u in self.must_land):
            return None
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
                    if end > finish:
                        finish = end
                    progressed = True
            if not progressed:
                return None  # agents waiting on each other
        return finish, flown

    # ---- what the sorties mean to the moves ---------------------------------------------------
    @staticmethod
    def sortie_order(plan) -> list:
        """(uav, sortie) by UAV, then in flight order."""
        return [(u, j) for u, ss in plan.sorties.items() for j in range(len(ss))]

    @staticmethod
    def ranker(plan):
        """(uav, sortie) -> its tie-break rank among candidates."""
        return lambda u, j: (u, j)

    @staticmethod
    def only_visit(search, u, j, plan=None) -> bool:
        """Sortie j of u in `plan` (default: the search's) lands at a point nothing else visits (nor
        was visited at the start)."""
        seen = search.memo("visits", visits) if plan is None else visits(plan)
        land = (search.plan if plan is None else plan).sorties[u][j][1]
        return seen[land] == 1 and land not in search.always

    @staticmethod
    def fly_over(plan, u, j) -> None:
        """Nothing to note: a point flown over is visited."""

    drop = staticmethod(drop_sortie)
