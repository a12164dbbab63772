"""plan_drl with the real environment: feasible plans checked by the simulator, greedy determinism,
the greedy-construct fallback, the model cache and the registry methods."""
import pytest

pytestmark = pytest.mark.slow  # tens of seconds

torch = pytest.importorskip("torch")

from coroute_ros.learning import planner as drl  # noqa: E402
from coroute_ros.learning.policy import CoroutePolicy  # noqa: E402
from coroute_ros.problem.errors import InputError  # noqa: E402
from coroute_ros.problem.generator import generate  # noqa: E402
from coroute_ros.simulation.simulator import simulate  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def untrained():
    torch.manual_seed(0)
    return CoroutePolicy(d=32, heads=4, layers=2, ff=64).eval()


@pytest.fixture(scope="module")
def model_file(tmp_path_factory, untrained):
    path = tmp_path_factory.mktemp("m") / "m.pt"
    torch.save({"format": "coroute.drl/1", "config": untrained.config, "model": untrained.state_dict(),
                "meta": {}}, path)
    return path


@pytest.mark.parametrize("team", [(1, 1), (2, 1), (2, 2), (4, 2)])
def test_sampling_returns_feasible_plan(untrained, team):
    inst = generate(8, 4, *team, seed=3)
    plan = drl.plan_drl(inst, samples=32, model=untrained, seed=1)
    res = simulate(inst, plan)
    assert res.feasible, res.violations
    assert abs(res.mission_time_s - plan.mission_time_s) < 0.1
    assert plan.planner["method"] == "drl" and plan.planner["samples"] == 32
    assert set(plan.planner) >= {"method", "samples", "model", "seconds"}
    assert "fallback" not in plan.planner


def test_greedy_deterministic_and_sampling_not_worse(untrained):
    inst = generate(10, 4, 2, 1, seed=5)
    a = drl.plan_drl(inst, decode="greedy", model=untrained)
    b = drl.plan_drl(inst, decode="greedy", model=untrained)
    assert a.to_dict()["uavs"] == b.to_dict()["uavs"] and a.mission_time_s == b.mission_time_s
    assert a.planner["method"] == "drl-greedy" and a.planner["samples"] == 1
    # seeded sampling is reproducible (the searches after it stop at a deadline, so they are off here)
    s = drl.plan_drl(inst, samples=64, model=untrained, seed=0, polish=0)
    s2 = drl.plan_drl(inst, samples=64, model=untrained, seed=0, polish=0)
    assert s.mission_time_s == s2.mission_time_s
    assert simulate(inst, s).feasible


def test_augment_and_mf_and_time_limit(untrained):
    inst = generate(8, 4, 2, 2, seed=6)
    p = drl.plan_drl(inst, samples=64, augment=True, model=untrained)
    assert simulate(inst, p).feasible and p.planner["samples"] == 64
    p = drl.plan_drl(inst, samples=16, agent_selection="mf", model=untrained)
    assert simulate(inst, p).feasible and p.planner["method"] == "drl-mf"
    p = drl.plan_drl(inst, samples=100_000, model=untrained, time_limit=0.05, chunk=16)
    assert simulate(inst, p).feasible and p.planner.get("time_limited") and p.planner["samples"] < 100_000


def test_fallback_when_nothing_feasible(untrained, monkeypatch):
    from coroute_ros.learning import env as env_mod

    inst = generate(8, 4, 2, 1, seed=7)
    # an environment whose every rollout is penalised: no sample counts as feasible
    monkeypatch.setattr(env_mod.CorouteEnv, "cost", lambda self, s: torch.full_like(self.mission_time(s), float("inf")))
    plan = drl.plan_drl(inst, samples=8, model=untrained)
    assert "greedy-construct" in plan.planner["fallback"]
    assert simulate(inst, plan).feasible


def test_fallback_when_simulator_refuses(untrained, monkeypatch):
    from coroute_ros.learning import env as env_mod
    from coroute_ros.simulation.plan import visit

    inst = generate(8, 4, 1, 1, seed=8)
    real = env_mod.CorouteEnv.to_plans

    def broken(self, batch, s, rows):
        plans = real(self, batch, s, rows)
        for p in plans:
            p.uavs["uav0"].append(visit("a0"))  # ends airborne: infeasible
        return plans

    monkeypatch.setattr(env_mod.CorouteEnv, "to_plans", broken)
    plan = drl.plan_drl(inst, samples=8, model=untrained)
    assert "refused by the simulator" in plan.planner["fallback"] and simulate(inst, plan).feasible


def test_model_file_cached_and_bad_input(model_file):
    inst = generate(6, 3, 1, 1, seed=9)
    a, shown = drl.load_model(str(model_file))
    b, _ = drl.load_model(str(model_file))
    assert a is b
    plan = drl.plan_drl(inst, samples=8, model=str(model_file))
    assert simulate(inst, plan).feasible and plan.planner["model"].endswith("m.pt")
    with pytest.raises(InputError):
        drl.plan_drl(inst, model="/nonexistent/model.pt")
    with pytest.raises(InputError):
        drl.plan_drl(inst, samples=0, model=str(model_file))
    with pytest.raises(InputError):
        drl.plan_drl(inst, decode="beam", model=str(model_file))


def test_registry_methods(model_file):
    from coroute_ros.methods.registry import plan as run

    inst = generate(6, 3, 2, 1, seed=10)
    for method in ("drl", "drl-greedy", "drl-mf"):
        p = run(inst, method, samples=8, model=str(model_file))
        assert simulate(inst, p).feasible and p.planner["method"] == method


def test_warm_up_loads_the_policy_a_first_plan_then_finds(model_file):
    """registry.warm_up (what a restarted planner node does at once): the model is in the cache
    before any plan, and the plan uses that same policy object."""
    from coroute_ros.methods import registry

    key = str(model_file.resolve())
    drl._MODELS.pop(key, None)
    registry.warm_up("drl", model=str(model_file))
    warmed = drl._MODELS[key][0]
    assert drl.load_model(str(model_file))[0] is warmed
    registry.warm_up("greedy-construct")  # nothing to load: no error


def test_shipped_model_if_present():
    if not drl.DEFAULT_MODEL or not (drl.PACKAGE_ROOT / drl.DEFAULT_MODEL).exists():
        pytest.skip("no shipped model yet")
    inst = generate(15, 5, 2, 1, seed=11)
    plan = drl.plan_drl(inst, samples=64)
    assert simulate(inst, plan).feasible and plan.planner["model"] == drl.DEFAULT_MODEL


def test_replanning_from_mid_mission_state(untrained):
    """An instance with a `state` (UAVs airborne, part visited) still gets a feasible plan."""
    from coroute_ros.learning.env import CorouteEnv, nearest_policy
    from coroute_ros.learning.instance_batch import InstanceBatch

    inst = generate(10, 4, 2, 2, seed=13)
    env = CorouteEnv()
    batch = InstanceBatch.from_instances([inst])
    s = env.reset(batch, 1)
    for _ in range(5):
        s = env.step(s, nearest_policy(batch, env.observe(s)))
    mid = env.to_instance_with_state(batch, s, 0)
    assert mid.state is not None
    plan = drl.plan_drl(mid, samples=16, model=untrained)
    assert simulate(mid, plan).feasible


def test_assignment_rules_auto_single_and_joined(untrained):
    two_ugvs = generate(8, 4, 2, 2, seed=14)
    p = drl.plan_drl(two_ugvs, samples=32, model=untrained)
    assert p.planner["assignment"] == "earliest" and p.planner["samples"] == 32
    p = drl.plan_drl(generate(8, 4, 2, 1, seed=14), samples=32, model=untrained)
    assert p.planner["assignment"] == "proximity"
    p = drl.plan_drl(two_ugvs, samples=32, model=untrained, assignment="proximity+earliest")
    assert p.planner["assignment"] == "proximity+earliest" and p.planner["samples"] == 32
    assert simulate(two_ugvs, p).feasible
    for bad in ("nearest", "earliest+nearest"):
        with pytest.raises(InputError, match="assignment"):
            drl.plan_drl(two_ugvs, model=untrained, assignment=bad)


def test_polish_after_sampling_never_worse(untrained):
    """The local search after sampling starts from the best sample, so it can only help; its
    default (one descent) is reproducible; a negative budget is refused by name."""
    gains = 0
    for seed in range(3):
        inst = generate(10, 4, 1, 1, seed=40 + seed)
        # the polish alone (the 1-1 order-and-split search after it is off: test_split_search.py; the prefix
        # re-sampling too, whose second polished start has its own test below)
        raw = drl.plan_drl(inst, samples=32, model=untrained, seed=seed, polish=0, resplit=0, resample=0)
        pol = drl.plan_drl(inst, samples=32, model=untrained, seed=seed, resplit=0, resample=0)
        again = drl.plan_drl(inst, samples=32, model=untrained, seed=seed, resplit=0, resample=0)
        assert "polished_from_s" not in raw.planner
        r = simulate(inst, pol)
        assert r.feasible and abs(r.mission_time_s - pol.mission_time_s) < 0.1
        assert pol.mission_time_s <= raw.mission_time_s + 1e-6 and again.mission_time_s == pol.mission_time_s
        if pol.mission_time_s < raw.mission_time_s - 1e-6:
            gains += 1
            assert pol.planner["polished_from_s"] == pytest.approx(raw.mission_time_s, abs=0.1)
    assert gains  # an untrained policy leaves plenty to polish
    with pytest.raises(InputError, match="polish"):
        drl.plan_drl(inst, samples=4, model=untrained, polish=-1.0)


def test_one_time_budget_is_shared_by_the_stages(untrained, monkeypatch):
    """With a time limit every stage's deadline lies within it (the polish gets its weight's share of
    what is left when it starts); an explicit --polish S gets S seconds; 0 turns the stage off; with no
    time limit the budget is the default for the mission's size."""
    import time

    import coroute_ros.heuristics.polish as polish_module
    from coroute_ros.planners.defaults import POLISH_PATIENCE_MIN, default_budget_s

    calls = []

    def spy(inst, plan, deadline, seed=0, rounds=None, patience=None):
        calls.append((time.perf_counter(), deadline, patience))
        return None

    monkeypatch.setattr(polish_module, "polish", spy)
    small_two = generate(10, 4, 2, 1, seed=3)
    t0 = time.perf_counter()
    p = drl.plan_drl(small_two, samples=8, model=untrained, time_limit=0.6)
    end = t0 + 0.6
    assert calls and all(d <= end + 0.02 for _, d, _ in calls)
    assert calls[-1][2] == max(POLISH_PATIENCE_MIN, len(small_two.tasks))  # and it stops once converged
    assert p.planner["budget_s"] == 0.6 and "polish" in p.planner["seconds_by_stage"]
    # 2-1: the polish is the only search, so the last start's deadline is the budget's end
    assert calls[-1][1] == pytest.approx(end, abs=0.05)
    calls.clear()
    drl.plan_drl(small_two, samples=8, model=untrained, polish=0.3, resample=0)
    (start, deadline, _), = calls
    assert 0.25 < deadline - start <= 0.3
    calls.clear()
    p = drl.plan_drl(small_two, samples=8, model=untrained, polish=0, resample=0)
    assert not calls and "polish" not in p.planner["seconds_by_stage"]
    open_tasks = len(small_two.tasks) - len(small_two.start_visited())
    assert p.planner["budget_s"] == pytest.approx(default_budget_s(open_tasks), abs=1e-3)


def test_resampling_by_default_on_missions_planned_from_their_start_and_its_option(untrained):
    """Prefix re-sampling runs RESAMPLE_ROUNDS rounds of 4 prefixes x max(RESAMPLE_MIN_ROWS, samples / 8) rows on
    missions planned from their start (not on mid-mission replans), `resample` rounds when given, none
    with 0; the option must be a whole number >= 0."""
    from coroute_ros.learning.prefix_search import FRACTIONS
    from coroute_ros.planners.defaults import RESAMPLE_MIN_ROWS, RESAMPLE_ROUNDS, RESAMPLE_ROWS_DIVISOR

    inst = generate(8, 4, 2, 1, seed=5)
    p = drl.plan_drl(inst, samples=8, model=untrained, polish=0)  # 8 / 8 rows: the floor
    assert p.planner["resampled_rows"] == RESAMPLE_ROUNDS * len(FRACTIONS) * max(RESAMPLE_MIN_ROWS,
                                                                                 8 // RESAMPLE_ROWS_DIVISOR)
    assert simulate(inst, p).feasible
    p = drl.plan_drl(inst, samples=256, model=untrained, polish=0, resample=1)
    assert p.planner["resampled_rows"] == len(FRACTIONS) * 256 // 8
    assert "resampled_rows" not in drl.plan_drl(inst, samples=32, model=untrained, resample=0).planner
    # a mid-mission replan (the fleet holds for it): not by default, when asked yes
    from builders import frozen_mid_mission

    mid, _ = frozen_mid_mission(inst, 0.3)
    assert mid.state is not None
    assert "resampled_rows" not in drl.plan_drl(mid, samples=32, model=untrained, polish=0).planner
    assert drl.plan_drl(mid, samples=32, model=untrained, polish=0, resample=1).planner["resampled_rows"] > 0
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(InputError, match="resample"):
            drl.plan_drl(inst, samples=4, model=untrained, resample=bad)


def test_the_better_of_two_polished_starts_is_kept():
    """polish_starts polishes each start and keeps the best; planner["polished_from_s"] is the
    winner's time before its polish (a poor greedy-construct plan and a DRL one, either order)."""
    import time

    from coroute_ros.heuristics.polish import polish
    from coroute_ros.heuristics.search_pipeline import polish_starts
    from coroute_ros.planners.greedy_construct import plan_greedy_construct

    inst = generate(10, 4, 2, 1, seed=6)
    poor = plan_greedy_construct(inst)
    good = drl.plan_drl(inst, samples=64, polish=0, resample=0,
                        model=CoroutePolicy(d=32, heads=4, layers=2, ff=64).eval())
    for starts in ([poor, good], [good, poor]):
        for s in starts:
            s.mission_time_s = simulate(inst, s).mission_time_s
        times = [s.mission_time_s for s in starts]
        planner = {}
        out = polish_starts(inst, list(starts), time.perf_counter() + 10.0, 0, planner, rounds=0, patience=None)
        r = simulate(inst, out)
        polished = [(polish(inst, s, time.perf_counter() + 5.0, 0, rounds=0) or s).mission_time_s for s in starts]
        assert r.feasible and r.mission_time_s == pytest.approx(min(polished), abs=1e-6)
        assert min(polished) <= min(times) + 1e-6
        if "polished_from_s" in planner:
            assert any(planner["polished_from_s"] == pytest.approx(t, abs=0.1) for t in times)


def test_a_budget_past_the_default_runs_more_rounds_and_keeps_the_best(untrained):
    """A round that converges early leaves time for more rounds from fresh samples, within the budget;
    the best plan is kept. A tiny mission's round converges long before three default budgets end."""
    import time

    from coroute_ros.planners.defaults import default_budget_s

    inst = generate(8, 4, 2, 1, seed=21)
    open_tasks = len(inst.tasks) - len(inst.start_visited())
    budget = 3 * default_budget_s(open_tasks)
    t = time.perf_counter()
    more = drl.plan_drl(inst, samples=16, model=untrained, time_limit=budget)
    assert time.perf_counter() - t < budget + 0.5
    r = simulate(inst, more)
    assert r.feasible and abs(r.mission_time_s - more.mission_time_s) < 0.1
    assert more.planner["rounds"] >= 2 and more.planner.get("best_round", 1) <= more.planner["rounds"]
    # a mid-mission replan spends its budget the same way (the fleet holds for it anyway)
    from builders import frozen_mid_mission

    mid, _ = frozen_mid_mission(inst, 0.3)
    t = time.perf_counter()
    replan = drl.plan_drl(mid, samples=16, model=untrained, time_limit=budget)
    assert time.perf_counter() - t < budget + 0.5
    assert replan.planner["rounds"] >= 2 and simulate(mid, replan).feasible
