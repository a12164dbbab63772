"""Vehicle parameters (PROBLEM.md section 2), all SI."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass


def uav_power_at(speed_mps: float) -> float:
    """The paper's power profile P(v) = 0.0461 v^3 - 0.5834 v^2 - 1.8761 v + 229.6 (W)."""
    v = speed_mps
    return 0.0461 * v**3 - 0.5834 * v**2 - 1.8761 * v + 229.6


@dataclass(frozen=True)
class VehicleParams:
    uav_speed: float = 10.0
    ugv_speed: float = 4.5
    uav_battery_j: float = 287700.0
    uav_power_w: float = 198.599
    recharge_s: float = 900.0

    FIELDS = ("uav_speed", "ugv_speed", "uav_battery_j", "uav_power_w", "recharge_s")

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

    def to_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data, field: str = "params") -> "VehicleParams":
        from .errors import InstanceError

        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise InstanceError(field, "must be an object")
        unknown = sorted(set(data) - set(cls.FIELDS))
        if unknown:
            raise InstanceError(f"{field}.{unknown[0]}", "unknown parameter")
        values = {}
        for name in cls.FIELDS:
            if name not in data:
                continue
            value = data[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InstanceError(f"{field}.{name}", "must be a number")
            allow_zero = name == "recharge_s"
            if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
                raise InstanceError(f"{field}.{name}", f"must be finite and positive, got {value}")
            values[name] = float(value)
        return cls(**values)
