"""What the fleet measured, for the replans (docs/ROS.md, Replans from what was measured).

A real fleet never flies the model: a headwind draws more per metre, traffic makes a UGV late, an
aged battery holds less. `WorldEstimate` learns that from the fleet's reports: each UAV leg the
fleet reports (metres, seconds, joules: the `visit` and `landed` events) and the highest battery
each UAV has shown. `planning_params` gives the vehicle parameters a replan should use: the model's
energy per metre and ground speed scaled by what was measured, the battery by its measured
capacity, so a steady headwind is planned for after the first legs and the reserve only covers
the noise.

`measured_state` corrects the state a replan starts from (the plan's own prediction, mission/commit.py)
with what the fleet reports: each UAV's battery at the end of its committed steps is its reported
battery less what the rest of those steps draws at the measured rate, and its time is shifted by
how late it is. Where the two differ the report wins, and the notes say by how much.
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque

from ..problem.instance import MissionState, UavState
from ..problem.params import VehicleParams
from ..simulation.plan import RECHARGE

WINDOW_LEGS = 24  # legs the estimate pools (the latest): enough to average the per-leg noise, short enough to follow
MIN_LEGS = 4  # before this many legs the model stands (a leg's noise is no world)
FACTOR_RANGE = (0.6, 2.0)  # an estimate outside this is a broken report, not a world
NOISE_Z = 1.0  # the energy margin a plan keeps: this many standard deviations of a sortie's energy ratio
# ... and the battery reserve: at least this many (above the margin: 3 in all). Measured at the planner's
# defaults (`coroute bench --suite disturbances-defaults`), 0.5 + 1.5 made windy missions faster (U15G5 2-1,
# 100 missions: +19.7 % against +25.2 %, 0 losing a UAV) but lost UAVs in 3 of 40 windy U45G15 4-2 missions
RESERVE_Z = 2.0
# the reserve until the legs have measured the noise (a world not yet seen): the first sorties fly on it.
# Measured (`coroute bench --suite disturbances-defaults --configs U15G5`, 100 missions a world): 0.15
# against 0.10, windy 0 missions losing a UAV against 3 (two on the first sortie's landing leg), gusty 26
# against 29, for +8.8 % against +7.3 % in the perfect world and +25.2 % against +24.1 % in the windy one
UNMEASURED_RESERVE = 0.15
SORTIE_LEGS = 4  # a sortie averages the noise of about this many legs (U15G5..U45G15 plans: 3 to 6)
NOTE_BATTERY_J = 500.0  # corrections smaller than these are not worth a note
NOTE_LATE_S = 5.0


class WorldEstimate:
    """Measured UAV energy per metre and ground speed against the model's, and battery capacity."""

    def __init__(self):
        self.legs = deque(maxlen=WINDOW_LEGS)  # (agent, metres, seconds, joules)
        self.capacity_j: dict = {}  # UAV -> the highest battery it has reported

    def observe_event(self, ev: dict) -> None:
        """A fleet event: its leg (visit, landed) and battery, where it carries them."""
        agent = ev.get("agent")
        if not isinstance(agent, str):
            return
        try:
            if ev.get("type") in ("visit", "landed") and "leg_m" in ev:
                m, s, j = float(ev["leg_m"]), float(ev["leg_s"]), float(ev["leg_j"])
                if m > 1.0 and s > 0 and j >= 0 and all(map(math.isfinite, (m, s, j))):
                    self.legs.append((agent, m, s, j))
            if ev.get("type") == "recharge_end" and "battery_j" in ev:
                self.observe_battery(agent, float(ev["battery_j"]))
        except (TypeError, ValueError):
            return

    def observe_battery(self, agent: str, battery_j: float) -> None:
        if math.isfinite(battery_j) and battery_j > self.capacity_j.get(agent, 0.0):
            self.capacity_j[agent] = battery_j

    def _ratios(self, params: VehicleParams, agent: str | None = None):
        legs = [leg for leg in self.legs if agent is None or leg[0] == agent]
        if len(legs) < MIN_LEGS:
            return 1.0, 1.0
        metres = sum(leg[1] for leg in legs)
        energy = sum(leg[3] for leg in legs) / (metres * params.energy_per_m)
        speed = metres / sum(leg[2] for leg in legs) / params.uav_speed
        lo, hi = FACTOR_RANGE
        return min(max(energy, lo), hi), min(max(speed, lo), hi)

    def noise(self, params: VehicleParams) -> float | None:
        """The standard deviation of the log of a leg's energy against the model's (None: too few legs)."""
        logs = [math.log(max(leg[3], 1e-9) / (leg[1] * params.energy_per_m)) for leg in self.legs]
        if len(logs) < MIN_LEGS:
            return None
        mean = sum(logs) / len(logs)
        return math.sqrt(sum((x - mean) ** 2 for x in logs) / (len(logs) - 1))

    def sortie_deviation(self, params: VehicleParams) -> float | None:
        """The standard deviation of a sortie's energy against the measured mean (None: too few legs):
        a leg's, of which a sortie of SORTIE_LEGS legs averages the noise (/ sqrt(SORTIE_LEGS)), with
        the uncertainty of the measured mean itself (/ sqrt(legs))."""
        sd = self.noise(params)
        if sd is None:
            return None
        return sd * math.sqrt(1.0 / SORTIE_LEGS + 1.0 / len(self.legs))

    def energy_margin(self, params: VehicleParams, prior: float) -> float:
        """How much more per metre a plan should draw than the measured mean: NOISE_Z deviations of a
        sortie's energy (`prior` until enough legs are in)."""
        sd = self.sortie_deviation(params)
        return prior if sd is None else NOISE_Z * sd

    def battery_reserve(self, params: VehicleParams, floor: float) -> float:
        """The share of the battery a plan keeps at every landing: RESERVE_Z deviations of a sortie's
        energy (UNMEASURED_RESERVE until enough legs are in), never less than `floor` (the operator's
        `battery_reserve`). With the margin it covers three deviations of the noise measured: a world
        without noise flies at the floor, a noisy one keeps what its noise needs."""
        sd = self.sortie_deviation(params)
        return max(floor, UNMEASURED_RESERVE if sd is None else RESERVE_Z * sd)

    def battery_health(self, params: VehicleParams) -> float:
        """The lowest measured capacity over the rating (1 until a UAV reports)."""
        if not self.capacity_j:
            return 1.0
        return min(1.0, max(FACTOR_RANGE[0], min(self.capacity_j.values()) / params.uav_battery_j))

    def planning_params(self, params: VehicleParams) -> VehicleParams:
        """The model's vehicles as measured: energy per metre, ground speed and capacity."""
        energy, speed = self._ratios(params)
        health = self.battery_health(params)
        if (energy, speed, health) == (1.0, 1.0, 1.0):
            return params
        # energy per metre = power / speed: the power carries the measured energy ratio times the speed ratio
        return dataclasses.replace(params, uav_speed=params.uav_speed * speed,
                                   uav_power_w=params.uav_power_w * energy * speed,
                                   uav_battery_j=params.uav_battery_j * health)

    def summary(self, params: VehicleParams) -> dict:
        """For the status: the pooled factors, each UAV's, and the legs behind them."""
        energy, speed = self._ratios(params)
        per_uav = {}
        for agent in sorted({leg[0] for leg in self.legs}):
            e, s = self._ratios(params, agent)
            per_uav[agent] = {"energy_factor": round(e, 4), "speed_factor": round(s, 4)}
        sd = self.noise(params)
        return {"legs": len(self.legs), "energy_factor": round(energy, 4), "speed_factor": round(speed, 4),
                "energy_noise": None if sd is None else round(sd, 4),
                "battery_health": round(self.battery_health(params), 4), "uavs": per_uav}


MIN_FLOWN_M = 300.0  # a leg under way shows its own rate once the UAV has flown this far on it


def leg_rate(agent: dict, leg_start, params: VehicleParams) -> float:
    """J/m the UAV `agent` (a fleet state entry) is drawing on the leg under way: measured since it
    left its last point (`leg_start`: x, y and battery there), or `params`' rate until it has flown
    far enough on it to tell. Within a leg the wind that drew it stays."""
    if agent.get("mode") != "flying" or not leg_start:
        return params.energy_per_m
    x0, y0, b0 = (float(v) for v in leg_start)
    flown = math.hypot(float(agent["x"]) - x0, float(agent["y"]) - y0)
    if flown < MIN_FLOWN_M:
        return params.energy_per_m
    return max(0.0, (b0 - float(agent["battery_j"])) / flown)


def draw_ahead(inst, agent: dict, steps: list, last: int, params: VehicleParams, leg_start=None) -> tuple:
    """(joules, metres) the UAV `agent` draws flying from where it is through steps[k:last] (k: its
    step under way): the rest of the leg under way at its own measured rate, the later legs at
    `params`' energy per metre."""
    x, y = float(agent["x"]), float(agent["y"])
    joules = metres = 0.0
    for i, s in enumerate(steps[int(agent.get("step", 0)):last]):
        t = inst.task(s.point)
        d = math.hypot(t.x - x, t.y - y)
        joules += d * (leg_rate(agent, leg_start, params) if i == 0 else params.energy_per_m)
        metres += d
        x, y = t.x, t.y
    return joules, metres


def measured_state(inst, state: MissionState, plan, timelines: dict, counts: dict, report: dict,
                   params: VehicleParams) -> tuple:
    """(state, notes): `state` (predicted, at the end of each UAV's committed steps of `plan`) with
    each reported UAV's battery and time from `report` ({"t": fleet time, "agents": {name:
    {"x", "y", "mode", "step", "battery_j"}}}, the fleet state message, for the revision `plan` is;
    "leg_starts": {name: [x, y, battery]} where each UAV began its leg under way), the rest of its
    committed steps flown at `params` (the measured vehicles; the leg under way at its own rate)."""
    agents, t_now = report.get("agents") or {}, float(report.get("t", 0.0))
    leg_starts = report.get("leg_starts") or {}
    uavs, notes = dict(state.uavs), []
    full_j, speed = params.uav_battery_j, params.uav_speed
    for name, predicted in state.uavs.items():
        a = agents.get(name)
        steps, tl = plan.uavs.get(name, []), timelines.get(name, [])
        if not isinstance(a, dict) or "battery_j" not in a or name not in counts:
            continue
        k, c = int(a.get("step", 0)), counts[name]
        if k > c or c > len(steps) or c == 0:
            continue  # ahead of what the plan committed, or nothing committed: the prediction stands
        late = 0.0
        recharges = [i for i in range(k, c) if steps[i].action == RECHARGE]
        if recharges:  # it recharges before then: full (as full as its battery holds) at the last one
            p = inst.task(steps[recharges[-1]].point)
            after = {"x": p.x, "y": p.y, "mode": "idle", "step": recharges[-1] + 1}
            battery = full_j - draw_ahead(inst, after, steps, c, params)[0]
        else:  # the committed legs still to fly, at the measured rate
            battery = float(a["battery_j"]) - draw_ahead(inst, a, steps, c, params, leg_starts.get(name))[0]
        if k < len(tl) and a.get("mode") in ("flying", "idle"):
            t = inst.task(steps[k].point)
            arrive = t_now + math.hypot(t.x - float(a["x"]), t.y - float(a["y"])) / speed
            late = arrive - tl[k].arrive_s if a.get("mode") == "flying" else max(0.0, t_now - tl[k].depart_s)
        ready = max(state.time_s, predicted.ready_s + late)
        battery = max(0.0, min(battery, full_j))
        if abs(battery - predicted.battery_j) >= NOTE_BATTERY_J or abs(ready - predicted.ready_s) >= NOTE_LATE_S:
            notes.append(f"{name} planned from the fleet's report: battery "
                         f"{(battery - predicted.battery_j) / 1000:+.1f} kJ, "
                         f"{ready - predicted.ready_s:+.0f} s against the plan's prediction")
        uavs[name] = UavState(predicted.at, ready, battery)
    return MissionState(state.time_s, state.visited, uavs, dict(state.ugvs)), notes
