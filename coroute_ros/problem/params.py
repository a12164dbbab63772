"""Vehicle parameters (docs/PROBLEM.md section 2), all SI: the one place their defaults live.

The node parameters (ros/planner_node.py), config/planner.yaml and the instance files read these
defaults (`VehicleParams()`, `PARAM_HELP`); a test holds the YAML to them.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

RECHARGE_MODELS = ("fixed", "linear")  # the timing of each is in problem/rules.py
MAX_BATTERY_RESERVE = 0.5  # a reserve of half the battery or more leaves no mission worth planning


def uav_power_at(speed_mps: float) -> float:
    """The paper's power profile P(v) = 0.0461 v^3 - 0.5834 v^2 - 1.8761 v + 229.6 (W)."""
    v = speed_mps
    return 0.0461 * v**3 - 0.5834 * v**2 - 1.8761 * v + 229.6


# name -> (unit, what it is); the order of the instance file's params object
PARAM_HELP = {
    "uav_speed": ("m/s", "UAV flight speed"),
    "ugv_speed": ("m/s", "UGV road speed"),
    "uav_battery_j": ("J", "UAV battery capacity"),
    "uav_power_w": ("W", "UAV power draw in flight"),
    "recharge_s": ("s", "recharge duration (fixed), or of a full recharge from empty (linear)"),
    "recharge_model": ("", "fixed: every recharge lasts recharge_s; linear: recharge_s times the fraction "
                           "of the battery to refill, at least recharge_min_s"),
    "recharge_min_s": ("s", "shortest recharge under the linear model"),
}
# name -> (unit, what it is): how the vehicles are flown rather than what they are; in the instance
# file's params object too, but not a scenario's vehicle parameter (the planner node sets it live)
OPERATING_HELP = {
    "battery_reserve": ("", f"fraction of uav_battery_j every landing must leave in the battery, in "
                            f"[0, {MAX_BATTERY_RESERVE})"),
}


@dataclass(frozen=True)
class VehicleParams:
    uav_speed: float = 10.0
    ugv_speed: float = 4.5
    uav_battery_j: float = 287700.0
    uav_power_w: float = 198.599
    recharge_s: float = 900.0
    recharge_model: str = "fixed"
    recharge_min_s: float = 0.0
    battery_reserve: float = 0.0

    ALL_FIELDS = tuple(PARAM_HELP)  # the vehicle's own parameters
    FILE_FIELDS = ALL_FIELDS + tuple(OPERATING_HELP)  # what the params object may hold
    # written to files only when they differ from the default (files of the fixed model without a
    # reserve read as they always did)
    OPTIONAL = {"recharge_model": "fixed", "recharge_min_s": 0.0, "battery_reserve": 0.0}

    @property
    def endurance_s(self) -> float:
        return self.uav_battery_j / self.uav_power_w

    @property
    def range_m(self) -> float:
        """Straight-line distance a full battery flies."""
        return self.endurance_s * self.uav_speed

    @property
    def energy_per_m(self) -> float:
        return self.uav_power_w / self.uav_speed

    def with_reserve(self, battery_reserve: float) -> "VehicleParams":
        """The same vehicles flown with another reserve (checked as the file's field is)."""
        return VehicleParams.from_dict({**self.to_dict(), "battery_reserve": battery_reserve})

    def to_dict(self) -> dict:
        out = {}
        for k, v in asdict(self).items():
            if k in self.OPTIONAL and v == self.OPTIONAL[k]:
                continue
            out[k] = v if isinstance(v, str) else float(v)
        return out

    @classmethod
    def from_dict(cls, data, field: str = "params") -> "VehicleParams":
        from .errors import InstanceError

        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise InstanceError(field, "must be an object")
        unknown = sorted(set(data) - set(cls.FILE_FIELDS))
        if unknown:
            raise InstanceError(f"{field}.{unknown[0]}", "unknown parameter")
        values = {}
        for name in cls.FILE_FIELDS:
            if name not in data:
                continue
            value = data[name]
            if name == "recharge_model":
                if value not in RECHARGE_MODELS:
                    raise InstanceError(f"{field}.{name}",
                                        f"must be one of {', '.join(RECHARGE_MODELS)}, got {value!r}")
                values[name] = value
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InstanceError(f"{field}.{name}", "must be a number")
            if name == "battery_reserve":
                if not (math.isfinite(value) and 0.0 <= value < MAX_BATTERY_RESERVE):
                    raise InstanceError(f"{field}.{name}", f"must be in [0, {MAX_BATTERY_RESERVE}), got {value}")
                values[name] = float(value)
                continue
            allow_zero = name in ("recharge_s", "recharge_min_s")
            if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
                raise InstanceError(f"{field}.{name}", f"must be finite and positive, got {value}")
            values[name] = float(value)
        return cls(**values)
