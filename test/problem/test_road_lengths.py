"""Edges with true lengths and shapes (instance format growth): shortest paths, the simulator and
old files, by hand-computed cases. Builders' tiny road: nodes at x = 0, 1000, 2000 m; UGV 5 m/s."""
import copy
import math

import numpy as np
import pytest

from builders import plan_doc, tiny_doc
from coroute_ros.problem.errors import InstanceError
from coroute_ros.problem.instance import Instance
from coroute_ros.problem.roads import RoadNetwork, point_along, polyline_length
from coroute_ros.simulation.plan import Plan
from coroute_ros.simulation.simulator import simulate

# the UAV flies g0 (0, 0) -> a0 (0, 3000) -> g1 (2000, 0): 3000 + 3605.55 m at 10 m/s, lands at 660.555 s
LANDING_S = (3000.0 + math.hypot(2000.0, 3000.0)) / 10.0


def _one_sortie(doc) -> float:
    inst = Instance.from_dict(doc)
    plan = Plan.from_dict(plan_doc({"uav0": [{"visit": "a0"}, {"recharge": "g1", "ugv": "ugv0"}]},
                                   {"ugv0": [{"recharge": "g1", "uav": "uav0"}]}))
    result = simulate(inst, plan, check_claim=False)
    assert result.feasible, result.violations
    return result.mission_time_s


def test_straight_edges_keep_their_meaning():
    doc = tiny_doc()
    inst = Instance.from_dict(doc)
    assert inst.roads.distance(0, 2) == pytest.approx(2000.0)
    assert inst.to_dict()["roads"] == doc["roads"]  # an old file is written back unchanged
    assert _one_sortie(doc) == pytest.approx(LANDING_S + 100.0)  # the UGV (400 s) waits for the UAV


def test_edge_length_delays_the_ugv_in_the_simulator():
    doc = tiny_doc()
    doc["roads"]["edges"][0] = [0, 1, 5000.0]  # a winding road: 5000 m instead of 1000 m
    inst = Instance.from_dict(doc)
    assert inst.roads.distance(0, 2) == pytest.approx(6000.0)
    # the UGV arrives at (5000 + 1000) / 5 = 1200 s, after the UAV: the recharge ends at 1300 s
    assert _one_sortie(doc) == pytest.approx(1300.0)
    assert Instance.from_dict(inst.to_dict()).roads.edges == inst.roads.edges
    assert inst.to_dict()["roads"]["edges"][0] == [0, 1, 5000.0]


def test_shortest_path_takes_the_detour_when_the_direct_road_is_longer():
    # triangle: 0-2 straight would be 2000 m but the road is 5000 m; 0-1-2 is 1000 + 1000 m
    roads = RoadNetwork(np.array([[0.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]]), [(0, 2), (0, 1), (1, 2)],
                        [5000.0, None, None])
    assert roads.distance(0, 2) == pytest.approx(2000.0)
    assert roads.path(0, 2) == [0, 1, 2]
    longer = RoadNetwork(roads.nodes, roads.edges, [2000.0, 1500.0, None])
    assert longer.path(0, 2) == [0, 2]
    assert longer.distance(0, 2) == pytest.approx(2000.0)


def test_shape_gives_the_length_and_the_polyline():
    # an L-shaped road from (0, 0) via (0, 1000) to (1000, 1000): 2000 m, not the 1414 m diagonal
    roads = RoadNetwork(np.array([[0.0, 0.0], [1000.0, 1000.0]]), [(0, 1)], None, [[[0.0, 1000.0]]])
    assert roads.distance(0, 1) == pytest.approx(2000.0)
    assert roads.edge_polyline(0, 1).tolist() == [[0.0, 0.0], [0.0, 1000.0], [1000.0, 1000.0]]
    assert roads.edge_polyline(1, 0).tolist() == [[1000.0, 1000.0], [0.0, 1000.0], [0.0, 0.0]]
    line = roads.path_polyline(1, 0)
    assert polyline_length(line) == pytest.approx(roads.distance(1, 0))
    assert point_along(line, 500.0).tolist() == [500.0, 1000.0]
    assert point_along(line, 1500.0).tolist() == [0.0, 500.0]
    assert point_along(line, 1e9).tolist() == [0.0, 0.0]


def test_shapes_and_node_ids_survive_the_file_round_trip():
    doc = tiny_doc()
    doc["roads"]["shapes"] = [[[500.0, 300.0]], None]
    doc["roads"]["node_ids"] = [11, 22, 33]
    inst = Instance.from_dict(doc)
    assert inst.roads.distance(0, 1) == pytest.approx(2 * math.hypot(500.0, 300.0))
    again = Instance.from_dict(copy.deepcopy(inst.to_dict()))
    assert again.to_dict()["roads"] == doc["roads"]


@pytest.mark.parametrize("mutate,field", [
    (lambda r: r["edges"].__setitem__(0, [0, 1, 900.0]), "roads.edges[0][2]"),  # shorter than the 1000 m line
    (lambda r: r["edges"].__setitem__(0, [0, 1, "far"]), "roads.edges[0][2]"),
    (lambda r: r["edges"].__setitem__(0, [0, 1, -5.0]), "roads.edges[0][2]"),
    (lambda r: r["edges"].__setitem__(0, [0, 1, 1000.0, 7]), "roads.edges[0]"),
    (lambda r: r.update(shapes=[None]), "roads.shapes"),
    (lambda r: r.update(shapes=[[[1.0]], None]), "roads.shapes[0][0]"),
    (lambda r: r.update(node_ids=[1, 2]), "roads.node_ids"),
    (lambda r: r.update(node_ids=[1, 1, 2]), "roads.node_ids"),
])
def test_bad_road_fields_are_refused_by_name(mutate, field):
    doc = tiny_doc()
    mutate(doc["roads"])
    with pytest.raises(InstanceError) as e:
        Instance.from_dict(doc)
    assert e.value.field == field, str(e.value)
    assert "\n" not in str(e.value)
