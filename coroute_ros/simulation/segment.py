"""The one timing algebra of sorties, over the kernel's rules (problem/rules.py): what every search times with.

A sortie is a UAV's flight from one recharge to the next, summarised by the metres its legs add up
to (summed in flight order; two stretches flown one after the other add their metres). Flown by a
UAV that takes off at t with battery b, it lands at t + metres / uav_speed with b - metres x
energy_per_m left, which must keep the reserve (Rules.battery_ok); the recharge that follows starts
when the UGV is there too and leaves the battery full (Rules.recharge). The methods take floats or
numpy arrays alike where the split search times whole neighbourhoods at once (`landing`, `kept`,
`spare_m`, `recharge_ends`).

Users: the plan builder (one leg at a time), polish's PlanTimer (fixed recharge orders), the
group search's GroupTimer (each stop first come, first served), the searches' battery filter
(`spare_m`) and the split's dynamic program. The simulator stays the judge (it also replays what a
real world did); test_search_timers.py holds the timers to it.
"""
from __future__ import annotations

from ..problem.rules import rules_of


class SortieClock:
    """The algebra bound to one instance (its rules and flight distances)."""

    __slots__ = ("rules", "fly", "_fly", "speed", "epm", "full_j", "floor_j", "recharge_end")

    def __init__(self, inst):
        self.rules = rules = rules_of(inst)
        self.fly = inst.flight_distances
        self._fly = self.fly.tolist()  # nested lists: scalar lookups 3x cheaper than numpy's, same floats
        self.speed, self.epm = rules.uav_speed, rules.energy_per_m
        self.full_j, self.floor_j = rules.full_j, rules.floor_j
        self.recharge_end = rules.recharge_end  # (landing_s, ugv_arrival_s, battery_j) -> end, battery full

    def metres(self, start: int, tasks, landing: int) -> float:
        """Metres of the sortie start -> tasks -> landing, legs added in flight order."""
        fly, p, d = self._fly, start, 0.0
        for k in tasks:
            d += fly[p][k]
            p = k
        return d + fly[p][landing]

    def landing(self, t, battery_j, metres):
        """(landing time, battery left) of a sortie of `metres` taking off at `t` with `battery_j`."""
        return t + metres / self.speed, battery_j - metres * self.epm

    def kept(self, battery_j):
        """The landing battery keeps the reserve (with the kernel's slack)."""
        return battery_j >= self.floor_j

    def spare_m(self, battery_j, metres):
        """Metres a sortie of `metres` taking off with `battery_j` could still add, keeping the reserve."""
        return (battery_j - self.floor_j) / self.epm - metres

    def recharge_ends(self, landing_s, ugv_arrival_s, battery_j):
        """`recharge_end` over arrays (broadcast)."""
        return self.rules.recharge_ends(landing_s, ugv_arrival_s, battery_j)

    def recharged(self, t: float, battery_j: float, metres: float, ugv_arrival_s: float):
        """The end of a sortie of `metres` flown from (t, battery_j) and the recharge after it, or None
        when its battery would not keep the reserve. After it the battery is `full_j`."""
        landed = battery_j - metres * self.epm
        if landed < self.floor_j:
            return None
        return self.recharge_end(t + metres / self.speed, ugv_arrival_s, landed)

    def spares_m(self, start: int, battery_j: float, sorties) -> list:
        """Per sortie of one UAV's (tasks, landing) in flight order, taking off from `start` with
        `battery_j`, then each from the previous landing with a full battery: `spare_m`."""
        out = []
        for tasks, landing in sorties:
            out.append(self.spare_m(battery_j, self.metres(start, tasks, landing)))
            start, battery_j = landing, self.full_j
        return out
