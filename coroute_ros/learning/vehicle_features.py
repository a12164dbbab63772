"""Vehicle parameters for the policy: dimensionless features, and random vehicle sets for training.

The policy sees an instance's vehicles as VEHICLE_FEATURES numbers, each 0 for the paper's vehicles
(`VehicleParams()`), so weights trained before these inputs existed (zero-initialised new columns)
behave exactly as before on the paper's vehicles:
- log(flight range / the paper's range): the range in the encoder's coordinate frame, which is
  metres / COORD_SCALE_M for every instance, so the ratio is the range over the area's scale;
- log((UGV speed / UAV speed) / the paper's ratio);
- log((recharge time / endurance) / the paper's ratio): recharge against a full sortie;
- 1 for the linear recharge model (docs/PROBLEM.md), else 0;
- recharge_min_s / recharge_s under the linear model, else 0.

`random_vehicles` draws the training ranges (battery 0.6-1.8x, UAV 7-16 m/s with the paper's
power profile, UGV 2.5-8 m/s, recharge 5-30 min, a share of linear recharges) as [B] tensors.
"""
from __future__ import annotations

import torch

from ..problem.params import VehicleParams, uav_power_at

VEHICLE_FEATURES = ("log_range", "log_speed_ratio", "log_recharge_per_endurance", "linear", "min_recharge_share")
PAPER = VehicleParams()

# ranges drawn for training
BATTERY_FACTOR = (0.6, 1.8)
UAV_SPEED_MPS = (7.0, 16.0)
UGV_SPEED_MPS = (2.5, 8.0)
RECHARGE_S = (300.0, 1800.0)
LINEAR_SHARE = 0.3
RECHARGE_MIN_SHARE = (0.0, 0.3)  # recharge_min_s / recharge_s for linear sets


def vehicle_features(battery_j, power_w, uav_speed, ugv_speed, recharge_s, linear, recharge_min_s) -> torch.Tensor:
    """[B, len(VEHICLE_FEATURES)] float32 from [B] tensors (SI units, `linear` bool)."""
    f64 = torch.float64
    battery_j, power_w, uav_speed, ugv_speed, recharge_s, recharge_min_s = (
        torch.as_tensor(x, dtype=f64) for x in (battery_j, power_w, uav_speed, ugv_speed, recharge_s, recharge_min_s))
    linear = torch.as_tensor(linear, dtype=torch.bool)
    endurance = battery_j / power_w
    log_range = torch.log(endurance * uav_speed / PAPER.range_m)
    log_speed = torch.log((ugv_speed / uav_speed) / (PAPER.ugv_speed / PAPER.uav_speed))
    paper_recharge = PAPER.recharge_s / PAPER.endurance_s
    log_recharge = torch.log((recharge_s.clamp(min=1.0) / endurance) / paper_recharge)
    min_share = torch.where(linear, recharge_min_s / recharge_s.clamp(min=1.0), torch.zeros_like(recharge_s))
    return torch.stack([log_range, log_speed, log_recharge, linear.to(f64), min_share.clamp(0.0, 1.0)], -1).float()


def features_of(params: VehicleParams) -> list:
    """The features of one instance's vehicles (a list of floats). The battery is what lies above the
    reserve: a UAV flown with a reserve is, to the policy, a UAV with that much less battery."""
    return vehicle_features([params.uav_battery_j * (1.0 - params.battery_reserve)], [params.uav_power_w],
                            [params.uav_speed], [params.ugv_speed],
                            [params.recharge_s], [params.recharge_model == "linear"],
                            [params.recharge_min_s])[0].tolist()


def random_vehicles(batch: int, rand, paper_share: float = 0.3) -> dict:
    """[B] float64 tensors battery_j, power_w, uav_speed, ugv_speed, recharge_s, recharge_min_s and the
    bool `linear`; `rand(*shape)` draws uniform [0, 1) float64 (the batch's generator). A share
    `paper_share` of the rows keeps the paper's vehicles exactly."""
    def between(lo_hi):
        lo, hi = lo_hi
        return lo + (hi - lo) * rand(batch)

    battery = PAPER.uav_battery_j * between(BATTERY_FACTOR)
    uav_speed = between(UAV_SPEED_MPS)
    power = uav_power_at(uav_speed)  # a polynomial: works on tensors
    ugv_speed = between(UGV_SPEED_MPS)
    recharge = between(RECHARGE_S)
    linear = rand(batch) < LINEAR_SHARE
    recharge_min = torch.where(linear, recharge * between(RECHARGE_MIN_SHARE), torch.zeros_like(recharge))
    paper = rand(batch) < paper_share
    out = {"battery_j": battery, "power_w": power, "uav_speed": uav_speed, "ugv_speed": ugv_speed,
           "recharge_s": recharge, "recharge_min_s": recharge_min}
    defaults = {"battery_j": PAPER.uav_battery_j, "power_w": PAPER.uav_power_w, "uav_speed": PAPER.uav_speed,
                "ugv_speed": PAPER.ugv_speed, "recharge_s": PAPER.recharge_s, "recharge_min_s": PAPER.recharge_min_s}
    for k, v in defaults.items():
        out[k] = torch.where(paper, torch.full_like(out[k], v), out[k])
    out["linear"] = linear & ~paper
    return out


def params_from_row(values: dict, row: int) -> VehicleParams:
    """The VehicleParams of row `row` of `random_vehicles`' output."""
    linear = bool(values["linear"][row])
    return VehicleParams(uav_speed=float(values["uav_speed"][row]), ugv_speed=float(values["ugv_speed"][row]),
                         uav_battery_j=float(values["battery_j"][row]), uav_power_w=float(values["power_w"][row]),
                         recharge_s=float(values["recharge_s"][row]),
                         recharge_model="linear" if linear else "fixed",
                         recharge_min_s=float(values["recharge_min_s"][row]) if linear else 0.0)

