"""The planner contract (planners/contract.py): planners propose; a refused or failed proposal is
replaced by greedy-construct's plan, once, with the reason recorded; bad options pass through."""
import pytest

from builders import tiny_instance
from coroute_ros.methods import registry
from coroute_ros.planners.contract import NoPlan, checked
from coroute_ros.problem.errors import InputError
from coroute_ros.simulation.plan import Plan, recharge, visit
from coroute_ros.simulation.simulator import simulate


def good(inst):
    """a0 (0, 3 km) then g1: 300 + 360.6 s of flight; the UGV is there at 400 s; recharge 100 s."""
    return Plan(inst.name, {"uav0": [visit("a0"), recharge("g1", "ugv0")]}, {"ugv0": [recharge("g1", "uav0")]},
                None, {"method": "mine"})


def test_a_feasible_proposal_is_kept_with_the_simulated_mission_time():
    inst = tiny_instance()
    plan = checked(inst, lambda: good(inst), {"method": "mine"})
    assert "fallback" not in plan.planner and plan.planner["method"] == "mine"
    assert plan.mission_time_s == pytest.approx(300.0 + 3605.551 / 10 + 100.0, abs=1e-3)
    assert plan.planner["seconds"] >= 0


@pytest.mark.parametrize("propose,why", [
    (lambda inst: Plan(inst.name, {"uav0": [visit("a0")]}, {}, 0.0, {}), "refused by the simulator: uav0"),
    (lambda inst: (_ for _ in ()).throw(NoPlan("nothing found")), "nothing found"),
    (lambda inst: (_ for _ in ()).throw(RuntimeError("solver exploded")), "RuntimeError: solver exploded"),
    (lambda inst: None, "no plan proposed"),
])
def test_a_refused_or_failed_proposal_falls_back_once_and_says_why(propose, why):
    inst = tiny_instance()
    info = {"method": "mine", "samples": 3}
    plan = checked(inst, lambda: propose(inst), info)
    assert plan.planner["fallback"].startswith("greedy-construct (") and why in plan.planner["fallback"]
    assert plan.planner["method"] == "mine" and plan.planner["samples"] == 3  # what the proposer recorded
    r = simulate(inst, plan)
    assert r.feasible and plan.mission_time_s == pytest.approx(r.mission_time_s)


def test_bad_options_are_the_callers_and_pass_through():
    inst = tiny_instance()

    def bad():
        raise InputError("samples", "must be >= 1")

    with pytest.raises(InputError, match="samples"):
        checked(inst, bad)


def test_registry_planners_run_under_the_contract_and_proposers_do_not(monkeypatch):
    import sys
    import types

    mod = types.ModuleType("fake_planners")
    mod.airborne = lambda inst, **_: Plan(inst.name, {"uav0": [visit("a0")]}, {}, 0.0, {"method": "airborne"})
    monkeypatch.setitem(sys.modules, "fake_planners", mod)
    monkeypatch.setitem(registry.METHODS, "airborne", ("fake_planners", "airborne", {}))
    inst = tiny_instance()
    raw = registry.get_proposer("airborne")(inst)
    assert not simulate(inst, raw).feasible
    plan = registry.plan(inst, "airborne")
    assert simulate(inst, plan).feasible and "final_recharge" in plan.planner["fallback"]


def test_plan_or_fallback_always_has_a_plan():
    inst = tiny_instance()
    plan, used = registry.plan_or_fallback(inst, "greedy-construct")
    assert used == "greedy-construct" and "fallback" not in plan.planner and simulate(inst, plan).feasible
    plan, used = registry.plan_or_fallback(inst, "no-such-method")
    assert used == "greedy-construct" and "no-such-method unavailable" in plan.planner["fallback"]
    assert simulate(inst, plan).feasible


def test_road_path_times_follow_the_ugv_speed():
    from coroute_ros.problem.rules import rules_of

    inst = tiny_instance()  # nodes 1 km apart, UGV 5 m/s
    assert rules_of(inst).road_path_times(inst.roads, [0, 1, 2], 50.0) == pytest.approx([50.0, 250.0, 450.0])
