"""The sortie algebra (simulation/segment.py), hand-computed on the tiny line instance: 10 m/s,
0.1 J/m, a 1000 J battery, a 100 s recharge (fixed or linear), g0 at (0, 0) and g1 2 km down the
road, a0 at (0, 3 km) and a1 at (2 km, 3 km)."""
import numpy as np
import pytest
from builders import tiny_instance

from coroute_ros.simulation.segment import SortieClock

AERIAL = ((0.0, 3000.0), (2000.0, 3000.0))


def test_a_sortie_is_its_legs_added_in_flight_order():
    inst = tiny_instance(aerial=AERIAL)
    clock = SortieClock(inst)
    g0, g1, a0, a1 = (inst.index(n) for n in ("g0", "g1", "a0", "a1"))
    assert clock.metres(g0, [a0, a1], g1) == pytest.approx(3000.0 + 2000.0 + 3000.0)
    assert clock.metres(g0, [], g1) == pytest.approx(2000.0)  # a relocation: straight to the landing
    # a sortie's metres are its stretches' metres added: g0 -> a0 then a0 -> a1 -> g1
    assert clock.metres(g0, [a0, a1], g1) == pytest.approx(clock.metres(g0, [], a0) + clock.metres(a0, [a1], g1))


def test_landing_battery_and_reserve():
    clock = SortieClock(tiny_instance(aerial=AERIAL, params={"battery_reserve": 0.25}))
    assert clock.landing(50.0, 1000.0, 6000.0) == pytest.approx((650.0, 400.0))
    assert clock.kept(400.0) and clock.kept(250.0) and not clock.kept(249.0)  # the reserve is 250 J
    assert clock.spare_m(1000.0, 6000.0) == pytest.approx(1500.0)  # 750 J above the reserve fly 7.5 km
    assert clock.spares_m(0, 800.0, [([], 1), ([2], 0)]) == pytest.approx(
        [5500.0 - 2000.0, 7500.0 - clock.metres(1, [2], 0)])  # the first from 800 J, the next from full
    t, left = clock.landing(0.0, 1000.0, np.array([1000.0, 8000.0]))
    assert t.tolist() == pytest.approx([100.0, 800.0]) and clock.kept(left).tolist() == [True, False]


def test_the_recharge_after_a_sortie_waits_for_the_ugv():
    clock = SortieClock(tiny_instance(aerial=AERIAL))
    # 6 km from t = 0: lands at 600 s with 400 J; a UGV there at 400 s recharges at once, one at 700 s later
    assert clock.recharged(0.0, 1000.0, 6000.0, 400.0) == pytest.approx(700.0)
    assert clock.recharged(0.0, 1000.0, 6000.0, 700.0) == pytest.approx(800.0)
    assert clock.recharged(0.0, 1000.0, 11000.0, 0.0) is None  # the battery would run dry
    assert clock.recharge_end(600.0, 400.0, 400.0) == pytest.approx(700.0)
    ends = clock.recharge_ends(np.array([600.0, 600.0]), np.array([400.0, 700.0]), np.array([400.0, 400.0]))
    assert ends.tolist() == pytest.approx([700.0, 800.0])


def test_a_linear_recharge_lasts_as_long_as_the_battery_is_empty():
    clock = SortieClock(tiny_instance(aerial=AERIAL, params={"recharge_model": "linear", "recharge_min_s": 20.0}))
    assert clock.recharged(0.0, 1000.0, 6000.0, 0.0) == pytest.approx(600.0 + 60.0)  # 600 J of 1000 missing
    assert clock.recharged(0.0, 1000.0, 1000.0, 0.0) == pytest.approx(100.0 + 20.0)  # 10 s, at least 20 s
