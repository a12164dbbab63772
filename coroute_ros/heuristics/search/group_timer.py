"""GroupTimer: a stop plan's (finish, metres flown), each stop's recharges first come, first served,
and what its sorties mean to the moves (the same questions PlanTimer answers for a plan)."""
from __future__ import annotations

from .plan_timer import SortieTimer


class GroupTimer(SortieTimer):
    """(finish, flown metres) of one UGV's group in a stop plan (plan_forms.SearchPlan.stops), from
    the state of PlanBuilder `b0` (the form's fixed recharges flown); each sortie by the one sortie
    algebra (simulation/segment.py). test_search_timers.py holds it to `simulate`."""

    def __init__(self, inst, b0, ugv, uavs):
        super().__init__(inst, {u: (b0.uavs[u].pos, b0.uavs[u].t, b0.uavs[u].battery) for u in uavs})
        self.ugv, self.uavs = ugv, list(uavs)
        self.start_ugv = (b0.ugvs[ugv].node, b0.ugvs[ugv].t)

    def evaluate(self, plan, served=None):
        """(finish time, flown metres) of the group, or None when a battery runs dry or a stop that
        must keep a landing gets none. `served` (a list) receives (uav, stop) per recharge in the
        order the UGV serves them."""
        sorties, full, drive = plan.sorties, self.clock.full_j, self._drive
        metres, recharged, speed = self.clock.metres, self.clock.recharged, self.clock.speed
        at = {u: list(self.uav0[u]) for u in self.uavs}  # [point, free from, battery]
        nxt = {u: 0 for u in self.uavs}
        gnode, gt = self.start_ugv
        flown = 0.0
        for k, (dest, required) in enumerate(plan.stops[self.ugv]):
            pending = [u for u in self.uavs if nxt[u] < len(sorties[u]) and sorties[u][nxt[u]][2] == k]
            if required and not pending:
                return None
            dnode = self._node_of[dest]
            while pending:
                best = None
                for u in pending:
                    d = metres(at[u][0], sorties[u][nxt[u]][0], dest)
                    t = at[u][1] + d / speed
                    if best is None or t < best[0] - 1e-12 or (abs(t - best[0]) <= 1e-12 and u < best[1]):
                        best = (t, u, d)
                _, u, d = best
                nxt[u] += 1
                if nxt[u] == len(sorties[u]) or sorties[u][nxt[u]][2] != k:
                    pending.remove(u)
                end = recharged(at[u][1], at[u][2], d, gt + drive[gnode][dnode])
                if end is None:
                    return None
                flown += d
                if served is not None:
                    served.append((u, k))
                gnode, gt = dnode, end
                at[u] = [dest, gt, full]
        assert all(nxt[u] == len(sorties[u]) for u in self.uavs), "a stop plan's sorties go in stop order"
        return max([self.t0, gt] + [x[1] for x in at.values()]), flown

    # ---- what the sorties mean to the moves ---------------------------------------------------
    def sortie_order(self, plan) -> list:
        """(uav, sortie) stop by stop, then by UAV, then in flight order."""
        by_stop = [[] for _ in plan.stops[self.ugv]]
        for u in self.uavs:
            for j, s in enumerate(plan.sorties[u]):
                by_stop[s[2]].append((u, j))
        return [x for b in by_stop for x in b]

    def ranker(self, plan):
        """(uav, sortie) -> its tie-break rank among candidates: (stop, UAV, place at the stop)."""
        rank, first = {}, {}
        for ui, u in enumerate(self.uavs):
            for j, s in enumerate(plan.sorties[u]):
                rank[u, j] = (s[2], ui, j - first.setdefault((u, s[2]), j))
        return lambda u, j: rank[u, j]

    def only_visit(self, search, u, j, plan=None) -> bool:
        """Sortie j of u in `plan` (default: the search's) is the one landing at a stop that must keep one."""
        plan = search.plan if plan is None else plan
        k = plan.sorties[u][j][2]
        return plan.stops[self.ugv][k][1] and not any(
            s[2] == k for w in self.uavs for i, s in enumerate(plan.sorties[w]) if (w, i) != (u, j))

    def fly_over(self, plan, u, j) -> None:
        """Sortie j of u flies over its stop's point: the stop need not keep a landing (in place)."""
        plan.stops[self.ugv][plan.sorties[u][j][2]][1] = False

    @staticmethod
    def drop(plan, u, j) -> None:
        del plan.sorties[u][j]
