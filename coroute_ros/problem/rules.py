"""The rules of the problem (docs/PROBLEM.md sections 1 and 5), written once.

Every component that times a plan computes through this module: the simulator (the judge), and
through the sortie algebra of simulation/segment.py the plan builder (constructive planners, the bilevel
assembly), the searches' timers and the split's dynamic program; mission commitment, the mock
fleet and the ROS Path stamps. Each rule (a leg's time and energy, the battery check, what lies
within reach, a UGV's drive, a recharge's start, duration and refill, the start-airborne rule,
recharge pairing) is a call or a constant from here, so changing a rule means editing this file
only. The one allowed twin is the batched torch environment (learning/env.py), held to the
simulator by a randomised test.

Timing, in short: a UAV leg of d metres takes d / uav_speed seconds and d * energy_per_m joules, and the
battery may never drop below the reserve (battery_reserve x uav_battery_j; 0 by default) less BATTERY_SLACK_J.
An aerial task must lie within half the usable range (the range the battery above the reserve flies) of a
ground point: a UAV must be able to fly there and back. A UGV drives the shortest road path at ugv_speed,
leaving at the end of its previous recharge. A recharge starts at the later of the UAV's landing and the UGV's
arrival (a UGV serves one UAV at a time: its arrival already follows the end of its previous recharge), lasts
`recharge_duration(battery on landing)` and leaves the battery full.
"""
from __future__ import annotations

import numpy as np

BATTERY_SLACK_J = 1e-6  # a leg may end this far below zero (float rounding of energy sums)
REACH_SLACK_M = 1e-6  # a task this far beyond the task radius is still within it (float rounding)
FIXED, LINEAR = "fixed", "linear"
RECHARGE_MODELS = (FIXED, LINEAR)


class Rules:
    """The timing rules bound to one set of vehicle parameters (problem/params.py)."""

    __slots__ = ("params", "uav_speed", "ugv_speed", "energy_per_m", "full_j", "reserve_j", "floor_j", "recharge_s",
                 "recharge_min_s", "recharge_model", "recharge_duration", "recharge_end")

    def __init__(self, params):
        self.params = params
        self.uav_speed = params.uav_speed
        self.ugv_speed = params.ugv_speed
        self.energy_per_m = params.energy_per_m
        self.full_j = params.uav_battery_j
        self.reserve_j = params.battery_reserve * params.uav_battery_j
        self.floor_j = self.reserve_j - BATTERY_SLACK_J  # the lowest battery a leg may leave
        self.recharge_s = params.recharge_s
        self.recharge_min_s = params.recharge_min_s
        self.recharge_model = params.recharge_model
        if self.recharge_model == FIXED:
            self.recharge_duration, self.recharge_end = self._fixed_duration, self._fixed_end
        elif self.recharge_model == LINEAR:
            self.recharge_duration, self.recharge_end = self._linear_duration, self._linear_end
        else:
            raise ValueError(f"recharge_model must be one of {RECHARGE_MODELS}, got {self.recharge_model!r}")

    # ---- UAV legs ---------------------------------------------------------------------------
    def flight_s(self, metres: float) -> float:
        return metres / self.uav_speed

    def energy_j(self, metres: float) -> float:
        return metres * self.energy_per_m

    def battery_ok(self, battery_j: float) -> bool:
        """A leg that leaves `battery_j` in the battery is allowed (it keeps the reserve)."""
        return battery_j >= self.floor_j

    def battery_ok_array(self, battery_j: np.ndarray) -> np.ndarray:
        """`battery_ok` over an array (the split search's vectorised sorties)."""
        return battery_j >= self.floor_j

    def range_left_m(self, battery_j: float) -> float:
        """Metres a UAV with `battery_j` can still fly keeping the reserve (with the slack the battery
        check allows)."""
        return (battery_j - self.floor_j) / self.energy_per_m

    @property
    def usable_range_m(self) -> float:
        """Metres a full battery flies keeping the reserve."""
        return self.range_left_m(self.full_j)

    @property
    def task_radius_m(self) -> float:
        """How far an aerial task may lie from its nearest ground point: a UAV leaving that point with
        a full battery must be able to come back to it."""
        return self.usable_range_m / 2.0

    def within_reach(self, ground_m, margin_m: float = 0.0):
        """An aerial task `ground_m` metres from its nearest ground point can be served (within
        `task_radius_m`, less `margin_m` a caller keeps to spare); floats or numpy arrays."""
        return ground_m <= self.task_radius_m - margin_m + REACH_SLACK_M

    def largest_reserve(self, farthest_m: float) -> float:
        """The largest battery reserve (a share of the battery) that keeps an aerial task `farthest_m`
        from its nearest ground point within reach (0 when even no reserve does not)."""
        return max(0.0, 1.0 - 2.0 * farthest_m * self.energy_per_m / self.full_j)

    def reaching_energy_per_m(self, farthest_m: float) -> float:
        """The energy per metre at which an aerial task `farthest_m` from its nearest ground point is
        just within reach of a full battery, with no reserve."""
        return self.full_j / max(2.0 * farthest_m, 1e-9)

    # ---- UGV --------------------------------------------------------------------------------
    def drive_s(self, road_m: float) -> float:
        return road_m / self.ugv_speed

    def road_path_times(self, roads, nodes, depart_s: float) -> list:
        """When a UGV leaving `nodes[0]` at `depart_s` passes each node of the road path `nodes`
        (for the fleet's motion and the Path stamps; the simulator times the whole drive at once)."""
        out, t = [depart_s], depart_s
        for a, b in zip(nodes, nodes[1:]):
            t += self.drive_s(roads.distance(a, b))
            out.append(t)
        return out

    def drive_waypoints(self, roads, nodes, depart_s: float) -> list:
        """[(t, x, y, node)] of a UGV leaving `nodes[0]` at `depart_s` along the road path `nodes`:
        every node it passes and every point of the true road shape between them (a shape point's
        time is its share of the edge's length; straight edges have none; `node` of a shape point
        is the node it came from). For the fleet's motion and the Path stamps."""
        times = self.road_path_times(roads, nodes, depart_s)
        x, y = roads.nodes[nodes[0]]
        out = [(times[0], float(x), float(y), int(nodes[0]))]
        for a, b, t0, t1 in zip(nodes, nodes[1:], times, times[1:]):
            line = roads.edge_polyline(a, b)
            if len(line) > 2:
                seg = np.hypot(*np.diff(line, axis=0).T)
                share = np.cumsum(seg)[:-1] / max(float(seg.sum()), 1e-9)
                out.extend((t0 + f * (t1 - t0), float(px), float(py), int(a)) for (px, py), f in zip(line[1:-1], share))
            bx, by = roads.nodes[b]
            out.append((t1, float(bx), float(by), int(b)))
        return out

    # ---- recharges --------------------------------------------------------------------------
    def _fixed_duration(self, battery_j: float) -> float:
        return self.recharge_s

    def _linear_duration(self, battery_j: float) -> float:
        missing = min(max(self.full_j - battery_j, 0.0), self.full_j)
        return max(self.recharge_min_s, self.recharge_s * missing / self.full_j)

    # recharge_end(landing_s, ugv_arrival_s, battery_j): `recharge`'s end alone, the searches' hot path
    # (the later of the two, as recharge_start, without a call)
    def _fixed_end(self, landing_s: float, ugv_arrival_s: float, battery_j: float) -> float:
        return (landing_s if landing_s > ugv_arrival_s else ugv_arrival_s) + self.recharge_s

    def _linear_end(self, landing_s: float, ugv_arrival_s: float, battery_j: float) -> float:
        return (landing_s if landing_s > ugv_arrival_s else ugv_arrival_s) + self._linear_duration(battery_j)

    @property
    def longest_recharge_s(self) -> float:
        """An upper bound on any recharge's duration (for estimates and solver horizons)."""
        return self.recharge_s if self.recharge_model == FIXED else max(self.recharge_s, self.recharge_min_s)

    @staticmethod
    def recharge_start(landing_s: float, ugv_arrival_s: float) -> float:
        """A recharge starts when both are there (the UGV's arrival already follows its previous recharge)."""
        return max(landing_s, ugv_arrival_s)

    def recharge(self, landing_s: float, ugv_arrival_s: float, battery_j: float) -> tuple:
        """(start, end) of a recharge: the UAV landed at `landing_s` with `battery_j` left, its UGV
        arrives at `ugv_arrival_s` (after its previous recharge). The battery is full at the end."""
        start = max(landing_s, ugv_arrival_s)
        return start, start + self.recharge_duration(battery_j)

    def recharge_ends(self, landing_s: np.ndarray, ugv_arrival_s: np.ndarray, battery_j: np.ndarray) -> np.ndarray:
        """`recharge`'s end over arrays (broadcast): the same rule, for the split search's sorties."""
        start = np.maximum(landing_s, ugv_arrival_s)
        if self.recharge_model == FIXED:
            return start + self.recharge_s
        missing = np.clip(self.full_j - battery_j, 0.0, self.full_j)
        return start + np.maximum(self.recharge_min_s, self.recharge_s * missing / self.full_j)

    # ---- start of planning ------------------------------------------------------------------
    def must_land_at_start(self, on_ground: bool, battery_j: float) -> bool:
        """A UAV that starts in the air or partly drained has flown: it must end on a UGV."""
        return (not on_ground) or battery_j < self.full_j - BATTERY_SLACK_J


def rules_of(inst) -> Rules:
    """The rules of an instance (cached on it)."""
    r = inst.__dict__.get("_rules")
    if r is None or r.params is not inst.params:
        r = Rules(inst.params)
        inst.__dict__["_rules"] = r
    return r


def pair_recharges(uav_routes: dict, ugv_routes: dict) -> tuple:
    """Match recharges across the two sides: the k-th recharge of UAV u on UGV g is the k-th
    recharge of u in g's list. Returns (pairs, problems): pairs {(uav, k_uav): (ugv, k_ugv)} for
    every matched position, problems a list of
      ("mismatch", uav, k_uav, ugv, k_ugv)  the matched steps name different points (first per pair);
      ("uav_unmatched", uav, k_uav, ugv)    u's recharge on g has no counterpart in g's list;
      ("ugv_unmatched", ugv, k_ugv, uav)    g's recharge of u has no counterpart in u's list."""
    pairs, problems = {}, []
    for u, usteps in uav_routes.items():
        for g, gsteps in ugv_routes.items():
            mine = [k for k, s in enumerate(usteps) if s.action == "recharge" and s.partner == g]
            theirs = [k for k, s in enumerate(gsteps) if s.partner == u]
            bad = False
            for ku, kg in zip(mine, theirs):
                pairs[(u, ku)] = (g, kg)
                if not bad and usteps[ku].point != gsteps[kg].point:
                    problems.append(("mismatch", u, ku, g, kg))
                    bad = True
            if len(mine) > len(theirs):
                problems.append(("uav_unmatched", u, mine[len(theirs)], g))
            elif len(theirs) > len(mine):
                problems.append(("ugv_unmatched", g, theirs[len(mine)], u))
    return pairs, problems
