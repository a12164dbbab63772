"""Named vehicle sets: the paper's and the user-like variations the benchmarks and validation use.

Each spans one axis of the training ranges of learning/vehicle_features.py (battery, UAV speed with its power,
UGV speed, recharge time and model); `coroute bench --suite vehicles` runs them all, training validates on a
few. A name reads as what differs from the paper's vehicles."""
from __future__ import annotations

import dataclasses

from .errors import InstanceError
from .params import VehicleParams, uav_power_at

PAPER = VehicleParams()


def _uav_at(speed: float) -> dict:
    return {"uav_speed": speed, "uav_power_w": uav_power_at(speed)}


VEHICLE_SETS = {
    "paper": {},
    "battery-0.7x": {"uav_battery_j": 0.7 * PAPER.uav_battery_j},
    "battery-1.5x": {"uav_battery_j": 1.5 * PAPER.uav_battery_j},
    "uav-14mps": _uav_at(14.0),
    "uav-8mps": _uav_at(8.0),
    "ugv-7mps": {"ugv_speed": 7.0},
    "ugv-3mps-recharge-25min": {"ugv_speed": 3.0, "recharge_s": 1500.0},
    "linear-recharge-10min": {"recharge_s": 600.0, "recharge_model": "linear", "recharge_min_s": 120.0},
}


def vehicle_set(name: str) -> VehicleParams:
    """The VehicleParams of a named set, or InstanceError naming `vehicles`."""
    if name not in VEHICLE_SETS:
        raise InstanceError("vehicles", f"unknown vehicle set {name!r}; one of {', '.join(VEHICLE_SETS)}")
    return dataclasses.replace(PAPER, **VEHICLE_SETS[name])
