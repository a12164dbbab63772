"""Candidate-restricted decoding: with every allowed action a candidate it is the dense head
exactly; restricted, it only ever picks allowed actions; it is off unless asked."""
import pytest
import torch

from coroute_ros.learning.rollout import rollout
from coroute_ros.learning.env import CorouteEnv
from coroute_ros.learning.instance_batch import InstanceBatch
from coroute_ros.learning.planner import _candidates, load_model
from coroute_ros.learning.sparse_decoder import candidate_scores
from coroute_ros.problem.generator import generate

torch.set_num_threads(1)


def _setup(aerial, ground, uavs, ugvs, seed=3, vehicle_aware=False):
    policy, _ = load_model(None)
    params = None
    if vehicle_aware:  # the shipped weights with vehicle and UGV inputs that are not zero, on other vehicles
        from coroute_ros.learning.policy import CoroutePolicy
        from coroute_ros.problem.vehicle_sets import vehicle_set

        aware = CoroutePolicy(**dict(policy.config, vehicle_aware=True, ugv_aware=True)).eval()
        aware.load_compatible(policy.state_dict())
        g = torch.Generator().manual_seed(1)
        for layer in (aware.vehicle_embed, aware.node_bias_vehicle, aware.ugv_bias_vehicle, aware.node_bias_ugv):
            layer.weight.data.normal_(0.0, 0.5, generator=g)
        policy, params = aware, vehicle_set("linear-recharge-10min")
    batch = InstanceBatch.from_instances([generate(aerial, ground, uavs, ugvs, seed=seed, params=params)])
    return policy, batch, CorouteEnv(assignment="earliest")


@pytest.mark.parametrize("team,vehicle_aware", [((1, 1), False), ((2, 2), False), ((2, 1), True)])
def test_with_every_action_a_candidate_the_scores_are_the_dense_heads(team, vehicle_aware):
    policy, batch, env = _setup(15, 5, *team, vehicle_aware=vehicle_aware)
    n = batch.num_nodes
    with torch.inference_mode():
        cache = policy.encode(batch)
        state = env.reset(batch, 8)
        g = torch.Generator().manual_seed(0)
        checked = 0
        while not env.all_done(state):
            obs = env.observe(state)
            dense = policy.logits(cache, obs, 8)
            scores, actions = candidate_scores(policy, cache, obs, visits=n, landings=n)
            live = ~obs["done"]
            picked = dense.gather(1, actions)
            ok = torch.isfinite(scores) & live[:, None]
            assert torch.allclose(scores[ok], picked[ok], atol=1e-4)
            # every allowed action of a live row is among its candidates
            assert int(ok.sum()) == int(obs["mask"][live].sum())
            checked += int(ok.sum())
            u = torch.rand(dense.shape, generator=g)
            state = env.step(state, torch.where(obs["mask"], u, -1.0).argmax(1))
        assert checked > 100


def test_restricted_candidates_pick_allowed_nearby_actions_and_finish_feasibly():
    from coroute_ros.simulation.simulator import simulate

    policy, batch, env = _setup(45, 15, 2, 1)
    with torch.inference_mode():
        cache = policy.encode(batch)
        cost, _, state = rollout(policy, env, batch, cache, 16, "sample", torch.Generator().manual_seed(1),
                                 candidates=(4, 2))  # env.step refuses any masked action
    assert bool(state.done.all()) and not bool(state.failed.any())
    inst = batch.instance(0)
    for plan in env.to_plans(batch, state, list(range(16))):
        assert simulate(inst, plan, check_claim=False).feasible


def test_candidates_are_off_unless_asked_and_bad_values_are_refused():
    assert _candidates(0, 500) is None
    assert _candidates(24, 500) == (24, 8)
    assert _candidates(24, 10) == (10, 8)
    with pytest.raises(Exception, match="candidates"):
        _candidates(-1, 500)
