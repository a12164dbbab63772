"""The DRL policy and its decoders, against a tiny fake environment (the real one is tested too
when coroute_ros.learning.env is importable, in test_learning_planner.py)."""
import pytest

torch = pytest.importorskip("torch")

from coroute_ros.learning.decoding import decode, symmetry_coords  # noqa: E402
from coroute_ros.learning.rollout import PolicyRollout, rollout  # noqa: E402
from coroute_ros.learning.instance_batch import InstanceBatch  # noqa: E402
from coroute_ros.learning.policy import CoroutePolicy  # noqa: E402
from coroute_ros.problem.generator import generate  # noqa: E402
from fake_env import FakeEnv  # noqa: E402

torch.set_num_threads(1)


def small_policy(**kw):
    torch.manual_seed(0)
    return CoroutePolicy(d=32, heads=4, layers=2, ff=64, **kw)


def padded_batch():
    insts = [generate(5, 3, 1, 1, seed=1), generate(9, 4, 1, 1, seed=2)]
    return InstanceBatch.from_instances(insts)


def test_forward_backward_shapes_with_padding():
    batch = padded_batch()
    assert not bool(batch.node_valid.all())
    policy = small_policy()
    env = FakeEnv()
    whole = PolicyRollout(policy)
    cost, logp = whole(batch, env, samples=3)
    state = whole.last_state
    assert cost.shape == (6,) and logp.shape == (6,)
    assert torch.isfinite(logp).all() and bool(state.done.all())
    (logp * cost.detach()).mean().backward()
    grads = [p.grad for p in policy.parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)
    # the encoder embeddings are zero on padding and padding never changes valid outputs
    policy.eval()
    with torch.no_grad():
        cache = policy.encode(batch)
        assert torch.all(cache.h[~batch.node_valid] == 0)
        alone = policy.encode(InstanceBatch.from_instances([generate(5, 3, 1, 1, seed=1)]))
        n = alone.h.shape[1]
        assert torch.allclose(cache.h[0, :n], alone.h[0], atol=1e-5)


def test_logits_masked_and_grouped_equals_gathered():
    batch = padded_batch()
    policy = small_policy().eval()
    env = FakeEnv()
    with torch.no_grad():
        cache = policy.encode(batch)
        state = env.reset(batch, samples=4)
        obs = env.observe(state)
        grouped = policy.logits(cache, obs, samples=4)
        # force the non-grouped (gather) path by permuting rows
        perm = torch.randperm(obs["mask"].shape[0])
        obs_p = {k: v[perm] for k, v in obs.items()}
        gathered = policy.logits(cache, obs_p, samples=0)
    assert grouped.shape == obs["mask"].shape
    assert torch.all(torch.isinf(grouped[~obs["mask"]]))
    assert torch.allclose(grouped[perm][obs_p["mask"]], gathered[obs_p["mask"]], atol=1e-4)


def test_visit_and_recharge_keys_differ():
    batch = InstanceBatch.from_instances([generate(5, 3, 1, 1, seed=3)])
    policy = small_policy().eval()
    with torch.no_grad():
        cache = policy.encode(batch)
    n = batch.num_nodes
    assert not torch.allclose(cache.logit_k[:, :n], cache.logit_k[:, n:])


def test_encoder_runs_once_per_instance_for_many_samples():
    batch = InstanceBatch.from_instances([generate(5, 3, 1, 1, seed=4), generate(5, 3, 1, 1, seed=5)])
    policy = small_policy()
    env = FakeEnv()
    calls = []
    original = policy.encode

    def counting(b):
        calls.append(b.coords.shape[0])
        return original(b)

    policy.encode = counting
    costs, plans, info = decode(policy, env, batch, "sample", samples=96, chunk=16, want_plans=False)
    assert calls == [2]  # one encoder pass for both instances, shared by 6 chunks of 16 samples
    assert info["samples"] == 96 and costs.shape == (2,)
    # with augmentation: 8 views per instance, still one pass
    calls.clear()
    decode(policy, env, batch, "sample", samples=64, augment=True, chunk=4, want_plans=False)
    assert calls == [16]


def test_cache_tensors_not_copied_per_sample(monkeypatch):
    """Grouped rows use [B, samples] views: no [S, N, ...] gather of the per-instance cache."""
    batch = InstanceBatch.from_instances([generate(5, 3, 1, 1, seed=6)])
    policy = small_policy().eval()
    env = FakeEnv()
    with torch.no_grad():
        cache = policy.encode(batch)
        state = env.reset(batch, samples=64)
        obs = env.observe(state)
        n = batch.num_nodes
        seen = []
        real_index = torch.Tensor.__getitem__

        def spy(self, key):
            out = real_index(self, key)
            if self.dim() >= 3 and self.shape[0] == 1:  # a cache tensor [B, ...]
                seen.append(tuple(out.shape))
            return out

        monkeypatch.setattr(torch.Tensor, "__getitem__", spy)
        out = policy.logits(cache, obs, samples=64)
        monkeypatch.undo()
    assert out.shape == (64, 2 * n)
    # only [S, d] rows of the current node are taken from the cache, never [S, N, d] blocks
    assert all(len(shape) <= 2 for shape in seen), seen


def reference_uav_logits(policy, cache_h, obs, row):
    """The paper's UAV decoder written out for one row, unfused (checks the cached/fused path)."""
    import math

    import torch.nn.functional as F

    d, H = policy.d, policy.heads
    h = cache_h  # [N, d]
    n = h.shape[0]
    visited = obs["visited"][row].float()
    graph = (torch.cat([h, visited[:, None]], 1) @ policy.w_graph.weight.T + policy.w_graph.bias).mean(0)
    open_ = 1 - visited
    open_mean = (open_[:, None] * h).sum(0) / open_.sum().clamp(min=1)
    cur = int(obs["cur_node"][row])
    ctx = (graph + policy.w_open(open_mean)
           + policy.w_cur(torch.cat([h[cur], obs["fuel"][row].float().view(1)]))
           + policy.w_clock(obs["clock"][row].float().view(1) * 0.1))
    q = policy.glimpse_q(ctx).view(H, 1, d // H)
    k, v = policy.glimpse_kv(h).view(n, 2, H, d // H).permute(1, 2, 0, 3)
    m = obs["mask"][row]
    ok = m[:n] | m[n:]
    g = F.scaled_dot_product_attention(q, k, v, attn_mask=ok.view(1, 1, n)).reshape(d)
    g = policy.logit_q(policy.glimpse_out(g))
    kv = policy.logit_k(h)
    keys = torch.cat([kv, kv + policy.recharge_offset(h)], 0)
    return policy.clip * torch.tanh(keys @ g / math.sqrt(d))


def test_fused_decoder_matches_paper_formulas():
    batch = InstanceBatch.from_instances([generate(6, 3, 1, 1, seed=12)])
    policy = small_policy().eval()
    env = FakeEnv()
    with torch.no_grad():
        cache = policy.encode(batch)
        state = env.reset(batch, samples=5)
        for _ in range(3):
            obs = env.observe(state)
            out = policy.logits(cache, obs, samples=5)
            for r in range(5):
                if int(obs["phase"][r]) != 0:
                    continue
                ref = reference_uav_logits(policy, cache.h[0], obs, r)
                m = obs["mask"][r]
                assert torch.allclose(out[r][m], ref[m], atol=1e-4)
            state = env.step(state, out.argmax(1))


def test_greedy_decode_deterministic_and_sampling_best_of():
    batch = InstanceBatch.from_instances([generate(6, 3, 1, 1, seed=7)])
    policy = small_policy()
    env = FakeEnv()
    a, _, _ = decode(policy, env, batch, "greedy", want_plans=False)
    b, _, _ = decode(policy, env, batch, "greedy", want_plans=False)
    assert torch.equal(a, b)
    g = torch.Generator().manual_seed(0)
    s, _, _ = decode(policy, env, batch, "sample", samples=64, chunk=32, generator=g, want_plans=False)
    assert torch.isfinite(s).all()
    assert float(s[0]) <= float(a[0]) + 1e-3  # the first sample is the greedy rollout


def test_anytime_deadline_stops_early():
    import time

    batch = InstanceBatch.from_instances([generate(6, 3, 1, 1, seed=8)])
    policy = small_policy()
    costs, _, info = decode(policy, FakeEnv(), batch, "sample", samples=10_000, chunk=8,
                            deadline=time.perf_counter(), want_plans=False)
    assert info["timed_out"] and info["samples"] == 8 and torch.isfinite(costs).all()


def test_anytime_deadline_stops_a_chunk_under_way():
    """Past the deadline a later chunk stops unfinished and is dropped: only the first, small chunk
    (always finished) counts; a rollout told to stop at a time already past returns None."""
    import time

    from coroute_ros.learning.decoding import FIRST_CHUNK

    batch = InstanceBatch.from_instances([generate(6, 3, 1, 1, seed=8)])
    policy = small_policy()
    costs, _, info = decode(policy, FakeEnv(), batch, "sample", samples=10_000, chunk=1000,
                            deadline=time.perf_counter(), want_plans=False)
    assert info["timed_out"] and info["samples"] == FIRST_CHUNK and torch.isfinite(costs).all()
    with torch.inference_mode():
        cache = policy.encode(batch)
        assert rollout(policy, FakeEnv(), batch, cache, 4, abort_at=time.perf_counter() - 1.0) is None
        assert rollout(policy, FakeEnv(), batch, cache, 4, abort_at=time.perf_counter() + 60.0) is not None


def test_symmetry_coords_are_isometries():
    c = torch.rand(2, 7, 2)
    v = symmetry_coords(c).view(2, 8, 7, 2)
    d0 = torch.cdist(c, c)
    for k in range(8):
        assert torch.allclose(torch.cdist(v[:, k], v[:, k]), d0, atol=1e-5)
    assert torch.allclose(v[:, 0], c)


def test_rollout_inference_mode_has_no_grad():
    batch = InstanceBatch.from_instances([generate(5, 3, 1, 1, seed=9)])
    policy = small_policy()
    env = FakeEnv()
    with torch.inference_mode():
        cache = policy.encode(batch)
        cost, logp, _ = rollout(policy, env, batch, cache, 4, "sample")
    assert not cost.requires_grad and torch.all(logp == 0)


def test_sample_categorical_follows_softmax_and_never_picks_a_masked_action():
    """The sampler's frequencies match softmax(scores) (chi-square-free check: every frequency
    within 4 standard errors), masked (-inf) actions are never drawn, a row with one allowed
    action always draws it, and one seed gives one sequence."""
    from coroute_ros.learning.rollout import sample_categorical

    scores = torch.tensor([[0.0, 1.0, float("-inf"), 2.0, -1.0],
                           [float("-inf"), float("-inf"), float("-inf"), 0.3, float("-inf")]])
    rows = 20000
    g = torch.Generator().manual_seed(3)
    draws = sample_categorical(scores[:1].expand(rows, 5).contiguous(), g)
    freq = torch.bincount(draws, minlength=5).double() / rows
    p = torch.softmax(scores[0].double(), 0)
    err = torch.sqrt(p * (1 - p) / rows)
    assert freq[2] == 0
    assert torch.all((freq - p).abs() <= 4 * err + 1e-12), (freq, p)
    assert torch.all(sample_categorical(scores[1:].expand(1000, 5).contiguous(), g) == 3)
    a = sample_categorical(scores.repeat(50, 1), torch.Generator().manual_seed(9))
    b = sample_categorical(scores.repeat(50, 1), torch.Generator().manual_seed(9))
    assert torch.equal(a, b)


@pytest.mark.parametrize("ugv_aware", [False, True])
def test_uav_bias_equals_its_formula_entry_by_entry(ugv_aware):
    """The dynamic UAV bias of every allowed (row, node), computed entry by entry from the
    instance's tables and the MLP's weights, on a padded two-instance batch with other vehicles,
    non-zero vehicle weights and rows part-way through real rollouts; 0 where nothing is allowed.
    ugv_aware: plus the wait for the earliest UGV (after its recharges this round) and the delay."""
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.policy import FAR_H, HOUR_S
    from coroute_ros.problem.vehicle_sets import vehicle_set

    policy = small_policy(vehicle_aware=True, ugv_aware=ugv_aware).eval()
    g = torch.Generator().manual_seed(4)
    for p in policy.parameters():
        if p.dim() >= 1:
            p.data.normal_(0.0, 0.3, generator=g)
    insts = [generate(6, 3, 2, 1, seed=3, params=vehicle_set("battery-1.5x")), generate(9, 4, 2, 2, seed=5)]
    batch = InstanceBatch.from_instances(insts)
    env = CorouteEnv(assignment="earliest")
    with torch.inference_mode():
        cache = policy.encode(batch)
        state = env.reset(batch, 8)
        for _ in range(3):  # a few random steps, so rows differ in node, battery and clock
            state = env.step(state, torch.multinomial(state.mask.float(), 1, generator=g).squeeze(1))
        obs = env.observe(state)
        n = batch.num_nodes
        ridx, cur = obs["instance_index"].long(), obs["cur_node"].long()
        fuel = obs["fuel"].unsqueeze(-1)
        bias = policy._add_uav_bias(torch.zeros(obs["mask"].shape), cache, obs, ridx, cur, fuel, n)
        # inference builds the static table (not for ugv-aware models); the features' path agrees with it
        assert (cache.bias_static is None) == ugv_aware
        cache.bias_static = None
        direct = policy._add_uav_bias(torch.zeros(obs["mask"].shape), cache, obs, ridx, cur, fuel, n)
        assert torch.allclose(bias, direct, atol=1e-5)
        w0, b0 = policy.node_bias[0].weight, policy.node_bias[0].bias
        w2, b2 = policy.node_bias[2].weight, policy.node_bias[2].bias
        veh = policy.node_bias_vehicle.weight @ cache.vehicle.T  # [hidden, B]
        checked = 0
        for r in range(bias.shape[0]):
            b = int(ridx[r])
            power = batch.battery_j[b] / (cache.endurance_h[b] * HOUR_S)
            for i in range(n):
                allowed = bool(obs["mask"][r, i] or obs["mask"][r, n + i]) and int(obs["phase"][r]) == 0
                if not allowed:
                    assert bias[r, i] == 0 and bias[r, n + i] == 0
                    continue
                fly = float(batch.fly_time[b, cur[r], i]) / HOUR_S
                after = float(fuel[r, 0]) - fly * HOUR_S * float(power) / float(batch.battery_j[b])
                home = float(batch.home_energy[b, i] / batch.battery_j[b])
                f = torch.tensor([2 * fly, min(max(after, -2.0), 2.0), min(max(home, 0.0), 2.0), 0.0,
                                  0.5 * min(fly, 10.0)])
                hidden = w0 @ f + b0 + veh[:, b]
                if ugv_aware:
                    ready = min(float(state.plan_free[r, v]) / HOUR_S
                                + min(float(batch.road_time[b, state.plan_pos[r, v], i]) / HOUR_S, FAR_H)
                                for v in range(batch.num_ugvs) if bool(batch.ugv_valid[b, v]))
                    clock = float(obs["clock"][r])
                    wait = min(max(ready - clock - fly, -5.0), 5.0)
                    delay = 0.5 * min(max(max(clock + fly, ready) - clock, 0.0), 10.0)
                    hidden = hidden + policy.node_bias_ugv.weight @ torch.tensor([wait, delay])
                want = w2 @ torch.relu(hidden) + b2
                assert torch.allclose(torch.stack([bias[r, i], bias[r, n + i]]), want, atol=1e-4), (r, i)
                checked += 1
    assert checked > 20


def test_vehicle_aware_warm_start_equals_the_model_it_starts_from():
    """New vehicle inputs start at zero: the warm-started model decodes exactly like the shipped one
    on any vehicles; after a change to the new weights it differs only off the paper's vehicles."""
    from coroute_ros.learning.rollout import rollout
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.instance_batch import InstanceBatch

    from coroute_ros.learning.policy import CoroutePolicy

    old = CoroutePolicy(d=32, heads=4, layers=1, ff=64).eval()
    new = CoroutePolicy(d=32, heads=4, layers=1, ff=64, vehicle_aware=True).eval()
    new.load_compatible(old.state_dict())
    assert new.config["vehicle_aware"] and "vehicle_aware" not in old.config
    batch = InstanceBatch.random(12, 15, 5, 2, 1, torch.Generator().manual_seed(4), vehicles="random",
                                 paper_share=0.5)
    env = CorouteEnv()
    with torch.no_grad():
        before, _, _ = rollout(old, env, batch, old.encode(batch), 1, "greedy")
        same, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
        torch.nn.init.normal_(new.vehicle_embed.weight, std=1.0)
        new.node_bias_vehicle.weight.normal_(std=1.0)
        changed, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
    assert torch.equal(before, same)
    paper = ~batch.vehicle.any(1)
    assert 0 < int(paper.sum()) < 12
    assert not torch.equal(before[~paper], changed[~paper])
    # the paper's rows see zero features, but batch norm mixes rows in training only: eval is per row
    assert torch.equal(before[paper], changed[paper])


def test_ugv_aware_warm_start_equals_the_model_it_starts_from():
    """The UGV inputs start at zero too: the warm start decodes exactly like its model, and a change
    to their weights changes the rollouts of teams whose UGVs are away from the UAV."""
    from coroute_ros.learning.rollout import rollout
    from coroute_ros.learning.env import CorouteEnv
    from coroute_ros.learning.instance_batch import InstanceBatch

    from coroute_ros.learning.policy import CoroutePolicy

    old = CoroutePolicy(d=32, heads=4, layers=1, ff=64, vehicle_aware=True).eval()
    with torch.no_grad():  # a bias MLP whose output layer is trained (not its zero start)
        old.node_bias[2].weight.normal_(std=1.0, generator=torch.Generator().manual_seed(5))
    new = CoroutePolicy(d=32, heads=4, layers=1, ff=64, vehicle_aware=True, ugv_aware=True).eval()
    new.load_compatible(old.state_dict())
    assert new.config["ugv_aware"] and "ugv_aware" not in old.config
    assert CoroutePolicy.from_checkpoint({"config": new.config, "model": new.state_dict()}).ugv_aware
    batch = InstanceBatch.random(12, 15, 5, 2, 1, torch.Generator().manual_seed(4))
    env = CorouteEnv()
    with torch.no_grad():
        before, _, _ = rollout(old, env, batch, old.encode(batch), 1, "greedy")
        same, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
        new.node_bias_ugv.weight.normal_(std=3.0)
        changed, _, _ = rollout(new, env, batch, new.encode(batch), 1, "greedy")
    assert torch.equal(before, same)
    assert not torch.equal(before, changed)
