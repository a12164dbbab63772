"""The planner's watch over the fleet between recharge events (docs/ROS.md, The watch).

From the fleet's latest report and the measured vehicles (mission/measured.py), predict for every
UAV in the air its battery when it lands for its next recharge (what it has, less the rest of its
route to that landing at the measured energy per metre) and how late that landing is against the
plan. The coordinator replans at once when a predicted landing battery falls under the alarm level
or a landing is later than `max_delay_s`: Open-RMF replans a robot 10 s behind its schedule; a UAV
that would land inside its reserve is worth a replan well before it lands.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..simulation.plan import RECHARGE
from .measured import draw_ahead

AIRBORNE = ("flying", "idle")  # modes in which a UAV is between take-off and landing (idle: at a visited point)


@dataclass(frozen=True)
class LandingForecast:
    uav: str
    point: str  # where it lands for its next recharge
    battery_j: float  # predicted battery on landing
    late_s: float  # predicted landing time less the plan's


def forecast(inst, plan, timelines: dict, report: dict, params, committed: dict | None = None,
             leg_starts: dict | None = None) -> list:
    """A LandingForecast per reported UAV in the air with a recharge ahead in `plan` (of the revision
    `report` is for): committed or not, and on its last leg too, since a replan can turn a UAV
    around in the air (mission/model.py `_turns`). Late only where the landing is not among the
    steps the revision took over as committed (`committed`: agent -> count), whose times are the
    older prediction's. `params`: the vehicles as measured; `leg_starts`: {uav: (x, y, battery)}
    where each began its leg under way, whose own rate then draws the rest of it (mission/measured.py)."""
    out = []
    t_now = float(report.get("t", 0.0))
    for name, a in (report.get("agents") or {}).items():
        steps = plan.uavs.get(name)
        if not steps or not isinstance(a, dict) or a.get("mode") not in AIRBORNE or "battery_j" not in a:
            continue
        k = int(a.get("step", 0))
        landing = next((i for i in range(k, len(steps)) if steps[i].action == RECHARGE), None)
        if landing is None:
            continue  # it lands for good at the end of its route: nothing to recharge for
        joules, metres = draw_ahead(inst, a, steps, landing + 1, params, (leg_starts or {}).get(name))
        battery = float(a["battery_j"]) - joules
        tl = timelines.get(name, [])
        # only a UAV under way is late by the world: one idle may be held there by the planner
        late = (t_now + metres / params.uav_speed - tl[landing].arrive_s
                if a.get("mode") == "flying" and (committed or {}).get(name, 0) <= landing < len(tl) else 0.0)
        out.append(LandingForecast(name, steps[landing].point, battery, late))
    return out
