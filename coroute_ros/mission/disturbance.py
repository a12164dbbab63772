"""A world that is not the model: seeded disturbances the simulated fleet plays (docs/ROS.md,
A disturbed world).

The timing kernel (problem/rules.py) says what a leg, a drive or a recharge takes in the model;
a real fleet meets wind, payload, traffic and an aged battery. `Disturbance` holds the size of each
effect, `World` draws them: one draw per leg, drive and recharge, from a generator seeded by
(seed, agent, the agent's count of such draws), so the same seed replays the same world whatever
order the events come in. Off (`none`) by default: the paper's benchmarks fly the model.

Per UAV leg: a power factor (1 + uav_power_bias) x a mean-one log-normal of sigma uav_power_noise
(a headwind, a payload), and a ground-speed factor (1 + uav_speed_bias) x a log-normal of sigma
uav_speed_noise; the leg takes flight_s / speed factor and draws energy_j x power factor / speed
factor (power times the longer time). Per UGV drive: a speed factor as the UAV's, and with
probability ugv_stop_probability a stop (traffic, a crossing) of log-normal length with mean
ugv_stop_mean_s, as SVRPBench draws its delays. Per recharge: the kernel's duration x a log-normal
of sigma recharge_jitter. A UAV battery holds battery_health of its rating.
"""
from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..problem.errors import InputError


@dataclass(frozen=True)
class Disturbance:
    uav_power_bias: float = 0.0  # fraction: +0.05 draws 5 % more power than the model on average
    uav_power_noise: float = 0.0  # sigma of the per-leg log-normal power factor
    uav_speed_bias: float = 0.0  # fraction: -0.05 flies 5 % slower over the ground
    uav_speed_noise: float = 0.0
    ugv_speed_bias: float = 0.0
    ugv_speed_noise: float = 0.0
    ugv_stop_probability: float = 0.0  # chance a drive is held up once
    ugv_stop_mean_s: float = 0.0  # mean length of such a stop
    recharge_jitter: float = 0.0  # sigma of the per-recharge log-normal duration factor
    battery_health: float = 1.0  # share of the rated capacity the battery holds

    @property
    def is_none(self) -> bool:
        return self == Disturbance()

    def to_dict(self) -> dict:
        return asdict(self)


# field -> (lowest, highest) accepted
LIMITS = {
    "uav_power_bias": (-0.5, 1.0), "uav_power_noise": (0.0, 1.0),
    "uav_speed_bias": (-0.5, 0.5), "uav_speed_noise": (0.0, 1.0),
    "ugv_speed_bias": (-0.5, 0.5), "ugv_speed_noise": (0.0, 1.0),
    "ugv_stop_probability": (0.0, 1.0), "ugv_stop_mean_s": (0.0, 3600.0),
    "recharge_jitter": (0.0, 1.0), "battery_health": (0.5, 1.0),
}

PRESETS = {
    "none": Disturbance(),
    "calm": Disturbance(uav_power_bias=0.02, uav_power_noise=0.05, uav_speed_noise=0.02, ugv_speed_noise=0.05,
                        ugv_stop_probability=0.1, ugv_stop_mean_s=20.0, recharge_jitter=0.03, battery_health=0.99),
    "windy": Disturbance(uav_power_bias=0.05, uav_power_noise=0.10, uav_speed_bias=-0.02, uav_speed_noise=0.05,
                         ugv_speed_noise=0.10, ugv_stop_probability=0.2, ugv_stop_mean_s=30.0,
                         recharge_jitter=0.05, battery_health=0.98),
    "gusty": Disturbance(uav_power_bias=0.10, uav_power_noise=0.20, uav_speed_bias=-0.04, uav_speed_noise=0.10,
                         ugv_speed_noise=0.15, ugv_stop_probability=0.3, ugv_stop_mean_s=60.0,
                         recharge_jitter=0.10, battery_health=0.97),
}


def parse_disturbance(text: str, field: str = "disturbance") -> Disturbance:
    """A preset name, optionally followed by overrides: `windy`, `windy,battery_health=0.9`,
    `uav_power_bias=0.03,uav_power_noise=0.05` (from `none`). Refused with the field named."""
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        return PRESETS["none"]
    base = PRESETS["none"]
    if "=" not in parts[0]:
        if parts[0] not in PRESETS:
            raise InputError(field, f"unknown preset {parts[0]!r}; choose from {', '.join(PRESETS)} "
                                    "or give NAME=VALUE pairs")
        base = PRESETS[parts.pop(0)]
    values = base.to_dict()
    for part in parts:
        name, _, value = part.partition("=")
        name = name.strip()
        if name not in LIMITS:
            raise InputError(f"{field}.{name}", f"unknown disturbance; choose from {', '.join(LIMITS)}")
        try:
            number = float(value)
        except ValueError:
            raise InputError(f"{field}.{name}", f"must be a number, got {value.strip()!r}") from None
        lo, hi = LIMITS[name]
        if not (math.isfinite(number) and lo <= number <= hi):
            raise InputError(f"{field}.{name}", f"must be in [{lo}, {hi}], got {number}")
        values[name] = number
    return Disturbance(**values)


def describe(d: Disturbance) -> str:
    """The preset's name when it is one, else its fields that differ from none."""
    for name, preset in PRESETS.items():
        if d == preset:
            return name
    return ",".join(f"{f.name}={getattr(d, f.name):g}" for f in fields(d)
                    if getattr(d, f.name) != getattr(PRESETS["none"], f.name))


def _log_normal(rng, sigma: float) -> float:
    """A mean-one log-normal factor (1 exactly when sigma is 0)."""
    return 1.0 if sigma <= 0 else float(math.exp(sigma * rng.standard_normal() - 0.5 * sigma * sigma))


class World:
    """Draws the disturbances of one mission: deterministic in (seed, agent, draw count)."""

    def __init__(self, disturbance: Disturbance | None = None, seed: int = 0):
        self.disturbance = disturbance or PRESETS["none"]
        self.seed = int(seed)
        self.draws: dict = {}  # agent -> draws made (persisted with the fleet: a restart replays on)

    def _rng(self, agent: str):
        k = self.draws.get(agent, 0)
        self.draws[agent] = k + 1
        return np.random.default_rng([self.seed, zlib.crc32(agent.encode()), k])

    def uav_leg(self, agent: str) -> tuple:
        """(power factor, ground-speed factor) of the UAV's next leg."""
        d = self.disturbance
        if d.uav_power_bias == d.uav_power_noise == d.uav_speed_bias == d.uav_speed_noise == 0.0:
            return 1.0, 1.0
        rng = self._rng(agent)
        power = (1.0 + d.uav_power_bias) * _log_normal(rng, d.uav_power_noise)
        speed = (1.0 + d.uav_speed_bias) * _log_normal(rng, d.uav_speed_noise)
        return power, speed

    def ugv_drive(self, agent: str) -> tuple:
        """(speed factor, stop seconds) of the UGV's next drive."""
        d = self.disturbance
        if d.ugv_speed_bias == d.ugv_speed_noise == d.ugv_stop_probability == 0.0:
            return 1.0, 0.0
        rng = self._rng(agent)
        speed = (1.0 + d.ugv_speed_bias) * _log_normal(rng, d.ugv_speed_noise)
        stop = 0.0
        if d.ugv_stop_mean_s > 0 and rng.random() < d.ugv_stop_probability:
            stop = d.ugv_stop_mean_s * _log_normal(rng, 0.5)
        return speed, stop

    def recharge_factor(self, agent: str) -> float:
        d = self.disturbance
        return 1.0 if d.recharge_jitter == 0.0 else _log_normal(self._rng(agent), d.recharge_jitter)

    @property
    def battery_health(self) -> float:
        return self.disturbance.battery_health

    def to_dict(self) -> dict:
        return {"disturbance": self.disturbance.to_dict(), "seed": self.seed, "draws": dict(self.draws)}

    @classmethod
    def from_dict(cls, d: dict | None) -> "World":
        if not d:
            return cls()
        w = cls(Disturbance(**d.get("disturbance", {})), int(d.get("seed", 0)))
        w.draws = {str(k): int(v) for k, v in (d.get("draws") or {}).items()}
        return w
