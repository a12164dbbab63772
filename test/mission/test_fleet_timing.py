"""The mock fleet executes plans through the timing kernel, so it is held to the simulator like any
other fast path: on random instances of both recharge models, what the fleet executes takes, step
for step, the times the simulator computes for the same plan."""
import pytest

from coroute_ros.mission.simulated_fleet import Fleet
from coroute_ros.planners.greedy_construct import plan_greedy_construct
from coroute_ros.problem.generator import generate
from coroute_ros.problem.params import VehicleParams
from coroute_ros.simulation.simulator import simulate


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("model", ["fixed", "linear"])
def test_the_fleet_executes_what_the_simulator_computes(seed, model):
    params = VehicleParams(recharge_model=model, recharge_min_s=120.0 if model == "linear" else 0.0)
    inst = generate(12 + 3 * seed, 4 + seed % 3, 1 + seed % 3, 1 + seed % 2, seed=seed, params=params)
    plan = plan_greedy_construct(inst)
    res = simulate(inst, plan)
    assert res.feasible, res.violations
    f = Fleet(inst, plan)
    while True:
        evs = f.advance(float("inf"))
        if any(e.type == "routes_done" for e in evs) or not evs:
            break
    assert not f.violations, f.violations
    ex = f.executed()
    for name, timeline in res.timelines.items():
        done = ex.timings[name]
        assert len(done) == len(timeline), name
        for t_sim, t_fleet in zip(timeline, done):
            assert t_fleet["start_s"] == pytest.approx(t_sim.start_s, abs=1e-6)
            assert t_fleet["end_s"] == pytest.approx(t_sim.end_s, abs=1e-6)
    assert ex.mission_time_s == pytest.approx(res.mission_time_s, abs=1e-6)
    if model == "linear":  # a partly drained battery refills faster than a full recharge
        durations = [t.end_s - t.start_s for tl in res.timelines.values() for t in tl if t.action == "recharge"]
        assert min(durations) < params.recharge_s - 1.0 and min(durations) >= 120.0 - 1e-9
