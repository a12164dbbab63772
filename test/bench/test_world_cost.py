"""bench/world_cost.py's planner that knows the world: its means and noise are the world's own draws'."""
from __future__ import annotations

import math

import numpy as np
import pytest
from bench_scripts import load

from coroute_ros.mission.disturbance import PRESETS, World


@pytest.mark.parametrize("preset", ["calm", "windy", "gusty"])
def test_the_known_world_is_what_its_legs_draw_on_average(preset):
    world_cost = load("world_cost")
    world = World(PRESETS[preset], seed=7)
    legs = np.array([world.uav_leg("uav0") for _ in range(20000)])  # (power, ground speed) factors
    energy = legs[:, 0] / legs[:, 1]  # a leg's energy per metre against the model's
    known = world_cost.KnownWorld(PRESETS[preset])
    assert known._ratios(None) == pytest.approx((energy.mean(), 1.0 / (1.0 / legs[:, 1]).mean()), rel=0.005)
    assert known.noise(None) == pytest.approx(np.log(energy).std(), rel=0.02)
    assert known.battery_health(None) == PRESETS[preset].battery_health


def test_the_steady_world_keeps_the_biases_and_drops_the_noise():
    steady = load("world_cost").steady(PRESETS["windy"])
    world = World(steady, seed=1)
    assert {world.uav_leg("uav0") for _ in range(5)} == {(1.05, 0.98)}
    assert world.ugv_drive("ugv0") == (1.0, 0.0) and math.isclose(steady.battery_health, 0.98)
