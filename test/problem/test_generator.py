import numpy as np
import pytest

from coroute_ros.problem.errors import InstanceError
from coroute_ros.problem.generator import DISTRIBUTIONS, RADIUS_M, generate
from coroute_ros.problem.roads import PAPER_ROAD_ENDS_KM, paper_road_network


def test_paper_road_network_shape():
    roads = paper_road_network()
    assert roads.size == 28 and len(roads.edges) == 27
    junction = roads.node_of_position(6000, 8000)
    west_end = roads.node_of_position(3000, 8000)
    assert roads.distance(junction, west_end) == pytest.approx(3000.0)
    path = roads.path(west_end, roads.node_of_position(10000, 5000))
    assert junction in path and path[0] == west_end
    # the road distance is at least the straight line
    d = np.hypot(*(roads.nodes[:, None] - roads.nodes[None]).transpose(2, 0, 1))
    assert (roads.distances >= d - 1e-6).all()


@pytest.mark.parametrize("dist", DISTRIBUTIONS)
def test_generator_is_deterministic_for_a_seed(dist):
    a = generate(45, 15, 2, 2, dist, seed=11).to_dict()
    b = generate(45, 15, 2, 2, dist, seed=11).to_dict()
    c = generate(45, 15, 2, 2, dist, seed=12).to_dict()
    assert a == b
    assert a != c


@pytest.mark.parametrize("dist", DISTRIBUTIONS)
@pytest.mark.parametrize("aerial,ground", [(15, 5), (45, 15), (75, 25), (10, 3), (5, 28)])
def test_generator_sanity(dist, aerial, ground):
    for seed in range(3):
        inst = generate(aerial, ground, 4, 2, dist, seed=seed)
        assert inst.counts == (aerial, ground)
        assert len({t.id for t in inst.tasks}) == len(inst.tasks)
        ends = {inst.roads.node_of_position(x * 1000, y * 1000) for x, y in PAPER_ROAD_ENDS_KM}
        assert ends <= {t.road_node for t in inst.tasks if t.is_ground}
        assert len({t.road_node for t in inst.tasks if t.is_ground}) == ground
        assert inst.task(inst.depot).is_ground
        if aerial:
            nearest = inst.flight_distances[:, inst.ground_indices].min(axis=1)[~inst.is_ground]
            assert (nearest <= RADIUS_M + 1e-6).all()
        assert inst.team.uavs == ("uav0", "uav1", "uav2", "uav3")


def test_generator_refuses_bad_sizes():
    with pytest.raises(InstanceError, match="ground"):
        generate(10, 2)
    with pytest.raises(InstanceError, match="ground"):
        generate(10, 29)
    with pytest.raises(InstanceError, match="team"):
        generate(10, 5, 0, 1)


def test_task_points_within_reach_lie_inside_the_kernel_radius_and_repeat_with_the_seed():
    from coroute_ros.problem.generator import task_points_within_reach
    from coroute_ros.problem.rules import rules_of

    inst = generate(15, 5, 2, 1, seed=3)
    points = task_points_within_reach(inst, 5, seed=7)
    assert [p["id"] for p in points] == [f"new{k}" for k in range(5)]
    assert points == task_points_within_reach(inst, 5, seed=7)
    ground = inst.positions[inst.is_ground]
    radius = rules_of(inst).task_radius_m
    for p in points:
        assert p["kind"] == "aerial"
        assert np.hypot(ground[:, 0] - p["x"], ground[:, 1] - p["y"]).min() <= 0.95 * radius + 0.1
