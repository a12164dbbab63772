"""CorouteEnv: hand-computed cases, mask properties, and agreement with the plan simulator."""
import math

import numpy as np
import pytest
import torch

from coroute_ros.learning.env import CorouteEnv, nearest_policy, random_policy, run_policy
from coroute_ros.learning.instance_batch import InstanceBatch
from coroute_ros.problem.generator import generate, team_names
from coroute_ros.problem.instance import AERIAL, GROUND, Instance, Task
from coroute_ros.problem.params import VehicleParams
from coroute_ros.problem.roads import RoadNetwork
from coroute_ros.simulation.simulator import simulate

torch.set_num_threads(1)


def line_instance(uavs=1, ugvs=1, aerial=((1000.0, 1000.0),), params=None):
    """Two road nodes 3 km apart: g0 (depot) at (0, 0), g1 at (3000, 0), aerial points as given."""
    roads = RoadNetwork(np.array([[0.0, 0.0], [3000.0, 0.0]]), [(0, 1)])
    tasks = [Task("g0", GROUND, 0.0, 0.0, 0), Task("g1", GROUND, 3000.0, 0.0, 1)]
    tasks += [Task(f"a{i}", AERIAL, x, y) for i, (x, y) in enumerate(aerial)]
    return Instance("line", params or VehicleParams(), roads, tasks, "g0", team_names(uavs, ugvs))


def act(env, s, *actions):
    for a in actions:
        s = env.step(s, torch.tensor([a]))
    return s


def check_agreement(env, batch, state, rows=None):
    """Every finished row's plan is feasible and the simulator's mission time equals the env's."""
    rows = list(range(state.inst.numel())) if rows is None else rows
    cost = env.cost(state)
    for row, plan in zip(rows, env.to_plans(batch, state, rows)):
        assert bool(state.done[row]) and not bool(state.failed[row]), f"row {row} did not finish"
        inst = batch.instance(int(state.inst[row]))
        res = simulate(inst, plan)
        assert res.feasible, f"row {row} ({inst.name}): {[str(v) for v in res.violations[:3]]}"
        assert abs(res.mission_time_s - float(cost[row])) <= 0.1, (row, res.mission_time_s, float(cost[row]))


# ---- hand-computed cases -------------------------------------------------------------------
def test_one_uav_one_ugv_by_hand():
    inst = line_instance()
    batch = InstanceBatch.from_instances([inst])
    env = CorouteEnv()
    N = 3
    s = env.reset(batch)
    obs = env.observe(s)
    # a full UAV on the ground must visit: g1 and a0 open, no landing allowed, depot visited
    assert obs["mask"][0].tolist() == [False, True, True, False, False, False]
    assert obs["phase"].item() == 0 and obs["cur_node"].item() == 0 and obs["fuel"].item() == 1.0
    s = act(env, s, 2)  # visit a0: 1414.2 m
    t_a0 = math.hypot(1000, 1000) / 10.0
    assert s.uav_clock[0, 0].item() == pytest.approx(t_a0)
    assert s.uav_battery[0, 0].item() == pytest.approx(287700.0 - math.hypot(1000, 1000) * 19.8599)
    s = act(env, s, N + 1)  # land at g1
    land = t_a0 + math.hypot(2000, 1000) / 10.0
    obs = env.observe(s)
    assert obs["phase"].item() == 1
    assert obs["mask"][0].tolist() == [False, False, False, False, True, False]
    assert obs["landing"][0].tolist() == [False, True, False]
    assert obs["landing_time"][0, 1].item() == pytest.approx(land / 3600, rel=1e-6)
    s = act(env, s, N + 1)  # the UGV drives 3 km (666.7 s > landing) and recharges
    end = 3000 / 4.5 + 900.0
    assert bool(s.done[0]) and not bool(s.failed[0])
    assert env.cost(s).item() == pytest.approx(end)
    plan = env.to_plans(batch, s, [0])[0]
    assert plan.to_dict()["uavs"] == {"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]}
    assert plan.to_dict()["ugvs"] == {"ugv0": [{"recharge": "g1", "uav": "uav0"}]}
    res = simulate(inst, plan)
    assert res.feasible and res.mission_time_s == pytest.approx(end, abs=1e-6)


def test_two_uavs_share_one_ugv_second_waits():
    """Sortie order by clock, then one UGV recharges both at g1, one after the other."""
    inst = line_instance(uavs=2, aerial=((1000.0, 1000.0), (2000.0, -1000.0)))
    batch = InstanceBatch.from_instances([inst])
    env = CorouteEnv()
    N = 4
    s = env.reset(batch)
    assert s.active_uav.item() == 0  # equal clocks: the lower index first
    s = act(env, s, 2, N + 1)  # uav0: a0, land g1
    assert s.active_uav.item() == 1 and s.phase.item() == 0
    s = act(env, s, 3, N + 1)  # uav1: a1, land g1
    land0 = (math.hypot(1000, 1000) + math.hypot(2000, 1000)) / 10
    land1 = (math.hypot(2000, 1000) + math.hypot(1000, 1000)) / 10
    assert s.phase.item() == 1
    s = act(env, s, N + 1)  # serves the earlier landing (uav0 on ties)
    s = act(env, s, N + 1)
    arrive = 3000 / 4.5
    first_end = max(arrive, land0) + 900
    second_end = max(first_end, land1) + 900
    assert bool(s.done[0])
    assert env.cost(s).item() == pytest.approx(second_end)
    check_agreement(env, batch, s)


def test_mf_switches_uav_every_step_and_serves_landings_at_once():
    inst = line_instance(uavs=2, aerial=((1000.0, 1000.0), (2000.0, -1000.0)))
    batch = InstanceBatch.from_instances([inst])
    env = CorouteEnv(agent_selection="mf")
    N = 4
    s = env.reset(batch)
    actors = []
    for a in (2, 3, N + 1, N + 1):
        actors.append(s.active_uav.item())
        s = act(env, s, a)
    assert actors == [0, 1, 0, 1]
    assert bool(s.done[0])
    check_agreement(env, batch, s)


def test_masked_action_is_refused_and_done_rows_ignore_actions():
    batch = InstanceBatch.from_instances([line_instance()])
    env = CorouteEnv()
    s = env.reset(batch)
    with pytest.raises(ValueError):
        env.step(s, torch.tensor([0]))  # the depot is visited
    s = run_policy(env, batch, 1, lambda o: nearest_policy(batch, o))
    mask = env.observe(s)["mask"]
    assert bool(s.done[0]) and mask.sum().item() == 1
    before = env.cost(s).clone()
    s = env.step(s, mask.float().argmax(1))
    assert torch.equal(env.cost(s), before)


@pytest.mark.parametrize("two_ground_points", [False, True])
def test_hopeless_rows_end_failed_instead_of_looping(two_ground_points):
    """An aerial point out of reach (an unvalidated instance): with one ground point the UAV has no
    move and the row fails at once; with two it may relocate back and forth, and the row fails at
    max_steps. Either way it is done and penalised."""
    roads = RoadNetwork(np.array([[0.0, 0.0], [3000.0, 0.0]]), [(0, 1)])
    tasks = [Task("g0", GROUND, 0.0, 0.0, 0), Task("a0", AERIAL, 0.0, 20000.0)]
    if two_ground_points:
        tasks.append(Task("g1", GROUND, 3000.0, 0.0, 1))
    inst = Instance("hopeless", VehicleParams(), roads, tasks, "g0", team_names(1, 1))
    batch = InstanceBatch.from_instances([inst])
    env = CorouteEnv()
    g = torch.Generator().manual_seed(0)
    s = env.reset(batch, 4)
    steps = 0
    while not env.all_done(s):
        s = env.step(s, random_policy(env.observe(s), g))
        steps += 1
    assert steps <= env.max_steps(batch) and (steps > 0) == two_ground_points
    assert s.failed.all()
    assert (env.cost(s) >= env.mission_time(s) + 48000.0 - 1e-6).all()


def test_unfinished_rows_are_penalised():
    batch = InstanceBatch.from_instances([line_instance()])
    env = CorouteEnv(penalty_s=800 * 60)
    s = env.reset(batch)
    s = act(env, s, 2)
    assert env.cost(s).item() == pytest.approx(env.mission_time(s).item() + 48000.0)


# ---- mask properties -------------------------------------------------------------------------
@pytest.mark.parametrize("selection", ["sortie", "mf"])
def test_masks_never_strand_a_uav(selection):
    insts = [generate(15, 5, 2, 1, seed=1), generate(45, 15, 4, 2, seed=2), generate(0, 3, 1, 1, seed=3),
             generate(75, 25, 6, 4, seed=4, dist="rayleigh")]
    batch = InstanceBatch.from_instances(insts)
    env = CorouteEnv(selection)
    g = torch.Generator().manual_seed(0)
    s = env.reset(batch, 8)
    N = batch.num_nodes
    for _ in range(env.max_steps(batch)):
        if env.all_done(s):
            break
        obs = env.observe(s)
        mask = obs["mask"]
        live = ~s.done
        assert (mask.sum(1)[s.done] == 1).all()
        assert mask[live].any(1).all()
        uav_rows = live & (s.phase == 0)
        a = s.active_uav.clamp(min=0)
        pos = s.uav_pos.gather(1, a[:, None]).squeeze(1)
        battery = s.uav_battery.gather(1, a[:, None]).squeeze(1)
        energy = batch.energy[s.inst, pos]
        home = batch.home_energy[s.inst]
        # visits: unvisited, and the nearest ground point stays reachable after them
        visit = mask[:, :N] & uav_rows[:, None]
        assert not (visit & s.visited).any()
        assert ((energy + home - battery[:, None])[visit] <= 1e-6).all()
        # landings: ground points within the battery
        land = mask[:, N:] & uav_rows[:, None]
        assert (batch.is_ground[s.inst][land]).all()
        assert ((energy - battery[:, None])[land] <= 1e-6).all()
        # UGV phase: only where the active UGV's assigned UAVs wait, and no visits
        ugv_rows = live & (s.phase == 1)
        if ugv_rows.any():
            assert not mask[ugv_rows, :N].any()
            for r in torch.nonzero(ugv_rows).squeeze(1).tolist():
                v = int(s.active_ugv[r])
                mine = s.uav_landed[r] & (s.uav_ugv[r] == v)
                assert set(torch.nonzero(mask[r, N:]).squeeze(1).tolist()) == set(s.uav_pos[r][mine].tolist())
        s = env.step(s, random_policy(obs, g))
        # invariant: a UAV in the air can always reach a ground point
        valid = s.uav_valid
        assert (s.uav_battery[valid] >= -1e-6).all()
        left = s.uav_battery - batch.home_energy[s.inst[:, None], s.uav_pos]
        assert (left[valid] >= -1e-6).all()
    assert env.all_done(s) and not s.failed.any()


def test_proximity_assignment_uses_each_ugv_and_only_assigned_landings():
    """The paper's rule: each landed UAV goes to the UGV nearest (by road) to its landing point; with
    UGVs spread out, several UGVs get work (unlike the authors' code, which gives all to one)."""
    inst = generate(45, 15, 6, 3, seed=11)
    batch = InstanceBatch.from_instances([inst])
    env = CorouteEnv(assignment="proximity")
    s = env.reset(batch, 64)
    g = torch.Generator().manual_seed(1)
    used = set()
    previous_phase = s.phase.clone()
    for _ in range(env.max_steps(batch)):
        if env.all_done(s):
            break
        entered = (s.phase == 1) & (previous_phase == 0) & ~s.done  # assignment was made just now
        if entered.any():
            rows = entered
            for r in torch.nonzero(rows).squeeze(1).tolist():
                landed = s.uav_landed[r]
                for k in torch.nonzero(landed).squeeze(1).tolist():
                    v = int(s.uav_ugv[r, k])
                    used.add(v)
                    drive = batch.road_time[0, s.ugv_pos[r], s.uav_pos[r, k]]
                    assert drive[v] <= drive.min() + 1e-9
        previous_phase = s.phase.clone()
        s = env.step(s, random_policy(env.observe(s), g))
    assert len(used) >= 2


# ---- agreement with the simulator --------------------------------------------------------------
SIZES = [(0, 3), (15, 5), (45, 15), (60, 20), (75, 25)]
TEAMS = [(1, 1), (2, 1), (2, 2), (4, 2), (5, 3), (6, 4), (1, 3)]


def mixed_instances(seed: int) -> list:
    out = []
    for i, (a, gr) in enumerate(SIZES):
        for j, (u, v) in enumerate(TEAMS):
            if (i + j + seed) % 2 == 0 or a == 0:
                dist = ("uniform", "gaussian", "rayleigh")[(i + j) % 3]
                out.append(generate(a, gr, u, v, dist=dist, seed=100 * seed + 10 * i + j))
    return out


@pytest.mark.parametrize("selection,assignment,seed", [
    ("sortie", "proximity", 0), ("sortie", "earliest", 1), ("mf", "proximity", 2), ("mf", "earliest", 3)])
def test_random_rollouts_agree_with_simulator(selection, assignment, seed):
    """Random feasible rollouts over mixed sizes and teams padded into one batch: every plan is
    feasible and its simulated mission time equals the env's (hundreds of rollouts per case)."""
    insts = mixed_instances(seed)
    batch = InstanceBatch.from_instances(insts)
    env = CorouteEnv(selection, assignment)
    g = torch.Generator().manual_seed(seed)
    s = run_policy(env, batch, 48, lambda o: random_policy(o, g))
    assert s.inst.numel() >= 600
    check_agreement(env, batch, s)


def linear_model(inst, minimum_s: float):
    import dataclasses

    params = dataclasses.replace(inst.params, recharge_model="linear", recharge_min_s=minimum_s)
    return dataclasses.replace(inst, params=params)


@pytest.mark.parametrize("selection,assignment,seed", [
    ("sortie", "proximity", 4), ("sortie", "earliest", 5), ("mf", "earliest", 6)])
def test_random_rollouts_agree_with_simulator_under_the_linear_recharge(selection, assignment, seed):
    """The env's twin of the linear recharge rule: fixed and linear instances (minimums from 0 to
    above recharge_s) padded into one batch, random rollouts, the simulator's times."""
    insts = [linear_model(inst, [0.0, 120.0, 450.0, 1200.0][k % 4]) if k % 3 else inst
             for k, inst in enumerate(mixed_instances(seed))]
    assert {i.params.recharge_model for i in insts} == {"fixed", "linear"}
    batch = InstanceBatch.from_instances(insts)
    env = CorouteEnv(selection, assignment)
    g = torch.Generator().manual_seed(seed)
    s = run_policy(env, batch, 24, lambda o: random_policy(o, g))
    check_agreement(env, batch, s)


def test_greedy_policy_agrees_on_random_batches():
    batch = InstanceBatch.random(64, 15, 5, 2, 2, torch.Generator().manual_seed(5))
    for selection in ("sortie", "mf"):
        env = CorouteEnv(selection, "earliest")
        s = run_policy(env, batch, 1, lambda o: nearest_policy(batch, o))
        check_agreement(env, batch, s)


# ---- mid-mission starts ------------------------------------------------------------------------
def greedy_partway_instances() -> list:
    """States made by running greedy construction partway: some UAVs recharged elsewhere, one still
    in the air mid-sortie, the rest untouched; plus a state naming only some agents."""
    from coroute_ros.planners.greedy_construct import choose_ugv, fly_sortie
    from coroute_ros.planners.plan_builder import PlanBuilder
    from coroute_ros.problem.instance import MissionState, UavState, UgvState

    out = []
    for seed, (a, gr, u, v) in enumerate([(15, 5, 2, 1), (45, 15, 4, 2), (75, 25, 6, 4), (60, 20, 5, 3),
                                          (15, 5, 1, 1), (45, 15, 2, 2)]):
        inst = generate(a, gr, u, v, seed=500 + seed)
        b = PlanBuilder(inst)
        rng = np.random.default_rng(seed)
        names = list(inst.team.uavs)
        for k, name in enumerate(names):
            fly_sortie(b, name, rng, 0.3)
            if k < len(names) - 1 or len(names) == 1:  # the last one stays in the air (if several)
                point = b.nearest_ground(b.uavs[name].pos)
                land_t = b.uavs[name].t + b.fly[b.uavs[name].pos, point] / inst.params.uav_speed
                b.recharge(name, choose_ugv(b, point, land_t), point)
        ids = [t.id for t in inst.tasks]
        uavs = {n: UavState(ids[t.pos], t.t, t.battery) for n, t in b.uavs.items()}
        ugvs = {n: UgvState(t.node, t.t) for n, t in b.ugvs.items()}
        if seed == 3:  # a state that names only some agents: the others start at the depot
            uavs.pop(names[0])
            ugvs.pop(inst.team.ugvs[-1])
        visited = {ids[i] for i in np.flatnonzero(b.visited)}
        out.append(inst.with_state(MissionState(min(x.ready_s for x in uavs.values()), frozenset(visited), uavs, ugvs)))
    return out


@pytest.mark.parametrize("selection", ["sortie", "mf"])
def test_mid_mission_states_from_greedy_agree(selection):
    insts = greedy_partway_instances()
    batch = InstanceBatch.from_instances(insts)
    env = CorouteEnv(selection, "earliest" if selection == "mf" else "proximity")
    g = torch.Generator().manual_seed(7)
    s = run_policy(env, batch, 16, lambda o: random_policy(o, g))
    check_agreement(env, batch, s)
    assert (env.mission_time(s) >= batch.start_time[s.inst]).all()


def test_exported_env_states_replan_and_agree():
    """Run the env partway, export rows as mid-mission instances (some mid-sortie, some with UAVs
    waiting for a UGV), and roll out again from them."""
    batch = InstanceBatch.random(6, 30, 10, 3, 2, torch.Generator().manual_seed(3), dist="gaussian")
    env = CorouteEnv()
    g = torch.Generator().manual_seed(8)
    s = env.reset(batch, 4)
    exported = []
    for step in range(60):
        s = env.step(s, random_policy(env.observe(s), g))
        if step % 10 == 9:
            for r in range(0, s.inst.numel(), 5):
                if not bool(s.done[r]):
                    exported.append(env.to_instance_with_state(batch, s, r))
    assert len(exported) >= 10
    again = InstanceBatch.from_instances(exported)
    for selection in ("sortie", "mf"):
        env2 = CorouteEnv(selection)
        s2 = run_policy(env2, again, 4, lambda o: random_policy(o, g))
        check_agreement(env2, again, s2)


# ---- the random batch generator ------------------------------------------------------------------
def test_random_batch_matches_its_instances():
    batch = InstanceBatch.random(8, 20, 6, 2, 2, torch.Generator().manual_seed(4), dist="rayleigh")
    insts = batch.to_instances()
    again = InstanceBatch.from_instances([Instance.from_dict(i.to_dict()) for i in insts])  # validates
    for name in ("fly_time", "energy", "home_energy", "road_time"):
        assert torch.allclose(getattr(batch, name), getattr(again, name), rtol=1e-12, atol=1e-6), name
    assert torch.equal(batch.visited0, again.visited0) and torch.equal(batch.is_ground, again.is_ground)
    assert torch.allclose(batch.coords, again.coords)
    for inst in insts:
        ground = inst.positions[inst.is_ground]
        for end in ((3000, 8000), (10000, 5000), (10000, 12000)):
            assert np.min(np.hypot(*(ground - np.array(end)).T)) < 1e-6
        d = inst.flight_distances[:, inst.is_ground].min(1)
        assert d.max() <= 7000 + 1e-6
        assert inst.counts == (20, 6)


@pytest.mark.parametrize("dist", ["uniform", "gaussian", "rayleigh"])
def test_random_batch_is_seeded_and_spread_like_the_generator(dist):
    a = InstanceBatch.random(200, 15, 5, 1, 1, torch.Generator().manual_seed(9), dist=dist)
    b = InstanceBatch.random(200, 15, 5, 1, 1, torch.Generator().manual_seed(9), dist=dist)
    assert torch.equal(a.coords, b.coords)
    # mean distance from an aerial point to its nearest ground point, vs the numpy generator
    t = a.fly_time[:, 5:, :5].min(-1).values.mean().item() * 10.0
    ref = np.mean([generate(15, 5, dist=dist, seed=s).flight_distances[5:, :5].min(1).mean() for s in range(200)])
    assert abs(t - ref) / ref < 0.05


def test_repeated_batch_rows_map_back_to_their_instances():
    """The decoder's augmentation repeats every [B, ...] tensor of a batch (shallow copy); plans of
    such a batch must still name the right instance (through `source_index`)."""
    import copy

    insts = [generate(15, 5, 2, 1, seed=21), generate(30, 10, 3, 2, seed=22)]
    for batch in (InstanceBatch.from_instances(insts), InstanceBatch.random(2, 15, 5, 2, 1,
                                                                            torch.Generator().manual_seed(2))):
        rep = copy.copy(batch)
        for name, value in vars(batch).items():
            if isinstance(value, torch.Tensor) and value.dim() >= 1 and value.shape[0] == batch.size:
                setattr(rep, name, value.repeat_interleave(3, 0))
        env = CorouteEnv()
        g = torch.Generator().manual_seed(3)
        s = run_policy(env, rep, 4, lambda o: random_policy(o, g))
        assert s.inst.numel() == 24
        check_agreement(env, rep, s)
        assert [rep.instance(r).name for r in range(6)] == [batch.instance(r // 3).name for r in range(6)]


def test_clone_is_independent():
    batch = InstanceBatch.random(2, 15, 5, 2, 1, torch.Generator().manual_seed(6))
    env = CorouteEnv()
    g = torch.Generator().manual_seed(6)
    s = env.reset(batch, 3)
    for _ in range(5):
        s = env.step(s, random_policy(env.observe(s), g))
    c = s.clone()
    before = (s.uav_clock.clone(), s.visited.clone(), len(s.log_actor))
    while not env.all_done(c):
        c = env.step(c, random_policy(env.observe(c), g))
    assert torch.equal(s.uav_clock, before[0]) and torch.equal(s.visited, before[1]) and len(s.log_actor) == before[2]
    check_agreement(env, batch, c)


# ---- random vehicle sets --------------------------------------------------------------------------
def test_random_vehicle_batches_match_their_instances_and_the_simulator():
    """Each row's own vehicle set: the tensors equal those rebuilt from its Instance, every row's
    aerial points stay within the radius its range allows, and random rollouts agree with the
    simulator under fixed and linear recharges."""
    from coroute_ros.problem.generator import RADIUS_M, aerial_radius_factor

    batch = InstanceBatch.random(24, 15, 5, 2, 1, torch.Generator().manual_seed(11), vehicles="random",
                                 paper_share=0.25)
    insts = batch.to_instances()
    models = {i.params.recharge_model for i in insts}
    assert models == {"fixed", "linear"}
    assert len({i.params.uav_speed for i in insts}) > 10
    again = InstanceBatch.from_instances([Instance.from_dict(i.to_dict()) for i in insts])
    for name in ("fly_time", "energy", "home_energy", "road_time", "battery_j", "recharge_s", "recharge_min_s",
                 "uav_battery0"):
        assert torch.allclose(getattr(batch, name), getattr(again, name), rtol=1e-9, atol=1e-6), name
    assert torch.equal(batch.recharge_linear, again.recharge_linear)
    assert torch.allclose(batch.vehicle, again.vehicle, atol=1e-6)
    for inst in insts:
        reach = RADIUS_M * aerial_radius_factor(inst.params.range_m)
        assert inst.flight_distances[:, inst.is_ground].min(1).max() <= reach + 1e-6
    env = CorouteEnv("sortie", "earliest")
    g = torch.Generator().manual_seed(12)
    s = run_policy(env, batch, 16, lambda o: random_policy(o, g))
    check_agreement(env, batch, s)


def test_paper_vehicles_have_zero_features_and_other_sets_do_not():
    import dataclasses

    from coroute_ros.learning.vehicle_features import features_of

    paper = VehicleParams()
    assert features_of(paper) == [0.0] * 5
    assert features_of(dataclasses.replace(paper, uav_battery_j=2 * paper.uav_battery_j))[0] == pytest.approx(
        math.log(2.0), abs=1e-6)
    assert features_of(dataclasses.replace(paper, ugv_speed=9.0))[1] == pytest.approx(math.log(2.0), abs=1e-6)
    linear = features_of(dataclasses.replace(paper, recharge_model="linear", recharge_min_s=225.0))
    assert linear[3:] == pytest.approx([1.0, 0.25])
    # the default batch is the paper's: the same tensors as before vehicle sets existed
    a = InstanceBatch.random(4, 15, 5, 1, 1, torch.Generator().manual_seed(3))
    b = InstanceBatch.random(4, 15, 5, 1, 1, torch.Generator().manual_seed(3), vehicles="paper")
    assert torch.equal(a.coords, b.coords) and not a.vehicle.any()


@pytest.mark.parametrize("selection,assignment,seed", [("sortie", "proximity", 7), ("mf", "earliest", 8)])
def test_random_rollouts_keep_the_battery_reserve_as_the_simulator_does(selection, assignment, seed):
    """The env's twin of the reserve rule: instances flown with reserves of 0 to 30 % padded into one
    batch, random rollouts: every plan keeps the reserve (the simulator's check) at the env's time."""
    insts = []
    for k, (a, gr) in enumerate(SIZES[1:]):
        for j, (u, v) in enumerate(TEAMS[:4]):
            reserve = (0.0, 0.1, 0.2, 0.3)[(k + j) % 4]
            insts.append(generate(a, gr, u, v, seed=1000 * seed + 10 * k + j,
                                  params=VehicleParams(battery_reserve=reserve)))
    assert len({i.params.battery_reserve for i in insts}) == 4
    batch = InstanceBatch.from_instances(insts)
    env = CorouteEnv(selection, assignment)
    g = torch.Generator().manual_seed(seed)
    s = run_policy(env, batch, 24, lambda o: random_policy(o, g))
    check_agreement(env, batch, s)
