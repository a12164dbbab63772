"""Re-sampling from prefixes of the best rollout (learning/prefix_search.py) on the real env."""
import pytest

torch = pytest.importorskip("torch")

from coroute_ros.learning.decoding import decode  # noqa: E402
from coroute_ros.learning.rollout import rollout  # noqa: E402
from coroute_ros.learning.env import CorouteEnv  # noqa: E402
from coroute_ros.learning.instance_batch import InstanceBatch  # noqa: E402
from coroute_ros.learning.policy import CoroutePolicy  # noqa: E402
from coroute_ros.learning.prefix_search import incumbent_actions, resample_prefixes  # noqa: E402
from coroute_ros.problem.generator import generate  # noqa: E402
from coroute_ros.simulation.simulator import simulate  # noqa: E402

torch.set_num_threads(1)


def _setup():
    torch.manual_seed(0)
    policy = CoroutePolicy(d=32, heads=4, layers=2, ff=64).eval()
    insts = [generate(8, 4, 2, 1, seed=3), generate(6, 3, 2, 1, seed=4)]  # two instances, padded
    return policy, CorouteEnv(assignment="proximity"), InstanceBatch.from_instances(insts), insts


def test_prefix_rows_replay_their_actions_then_sample():
    policy, env, batch, _ = _setup()
    g = torch.Generator().manual_seed(1)
    with torch.inference_mode():
        cache = policy.encode(batch)
        cost, _, first = rollout(policy, env, batch, cache, 4, "sample", g)
        source = [incumbent_actions(first, r) for r in (0, 4)]  # one rollout of each instance
        lengths = torch.tensor([0, 3, len(source[0]) // 2, len(source[0]),
                                0, 2, len(source[1]) // 2, len(source[1])])
        longest = max(len(a) for a in source)
        actions = torch.zeros(8, longest, dtype=torch.long)
        for i, a in enumerate(source):
            actions[4 * i: 4 * i + 4, : len(a)] = a
        cost2, _, st = rollout(policy, env, batch, cache, 4, "sample", g, prefix=(actions, lengths))
    assert torch.isfinite(cost2).all()
    for r in range(8):
        took = incumbent_actions(st, r)
        n = int(lengths[r])
        assert torch.equal(took[:n], actions[r, :n]), r
    # the whole prefix replayed: the same rollout, the same cost
    assert float(cost2[3]) == pytest.approx(float(cost[0])) and float(cost2[7]) == pytest.approx(float(cost[4]))


def test_resampling_keeps_or_improves_the_incumbent_and_its_plan_is_feasible():
    policy, env, batch, insts = _setup()
    g = torch.Generator().manual_seed(2)
    base, _, _ = decode(policy, env, batch, "sample", samples=8, chunk=8, generator=g, want_plans=False)
    g = torch.Generator().manual_seed(2)
    best, plans, info = decode(policy, env, batch, "sample", samples=8, chunk=8, generator=g, resample=(16, 2))
    assert info["resampled"] == 2 * 2 * 4 * 16  # rounds x instances x fractions x rows
    assert (best <= base + 1e-6).all()
    assert bool((best < base - 1e-6).any()), "an untrained policy's best of 8 is easy to beat"
    for inst, plan, c, earlier, c0 in zip(insts, plans, best, info["replaced"], base):
        res = simulate(inst, plan)
        assert res.feasible and res.mission_time_s == pytest.approx(float(c), abs=0.1)
        # the incumbents it replaced, oldest first: the best fresh sample, then worse than each successor
        times = [simulate(inst, p).mission_time_s for p in earlier] + [res.mission_time_s]
        if earlier:
            assert times[0] == pytest.approx(float(c0), abs=0.1)
        assert all(a > b for a, b in zip(times, times[1:]))


def _incumbents(policy, env, batch, cache, g):
    """A first rollout of 4 rows per instance and each instance's best row in it: (best, states, rows)."""
    cost, _, st = rollout(policy, env, batch, cache, 4, "sample", g)
    j = cost.view(2, 4).argmin(1)
    return cost.view(2, 4).min(1).values.clone(), [st, st], [int(j[0]), 4 + int(j[1])]


@pytest.mark.parametrize("how", ["full-length prefixes", "a passed deadline"])
def test_the_incumbent_stays_with_full_length_prefixes_or_a_passed_deadline(how):
    """Replaying the whole incumbent re-times it (a hair apart at most) but is no better plan; past
    its deadline the search rolls out nothing."""
    import time

    policy, env, batch, _ = _setup()
    g = torch.Generator().manual_seed(3)
    options = {"rows": 4, "rounds": 1, "fractions": (1.0,)} if how == "full-length prefixes" else \
        {"rows": 8, "rounds": 2, "deadline": time.perf_counter() - 1.0}
    with torch.inference_mode():
        cache = policy.encode(batch)
        best, states, rows = _incumbents(policy, env, batch, cache, g)
        before, first_states, first_rows = best.clone(), list(states), list(rows)
        done = resample_prefixes(policy, env, batch, cache, best, states, rows, generator=g, **options)
    assert torch.equal(best, before) and rows == first_rows and all(a is b for a, b in zip(states, first_states))
    assert done == (0 if how == "a passed deadline" else 2 * 4)
