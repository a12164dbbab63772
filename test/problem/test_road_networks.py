"""Road networks by name (grid, planar) and the generator on them."""
import itertools

import numpy as np
import pytest

from coroute_ros.cli.main import main
from coroute_ros.problem.errors import InstanceError
from coroute_ros.problem.generator import generate
from coroute_ros.problem.instance import Instance
from coroute_ros.problem.road_networks import road_network


def test_a_grid_is_a_street_grid_over_the_papers_box():
    roads = road_network("grid:3x4")
    assert roads.size == 12 and len(roads.edges) == 3 * 3 + 2 * 4
    assert roads.nodes.min(axis=0).tolist() == [3000.0, 5000.0]
    # spacing 7 km / 3: corner to corner by road is the Manhattan distance
    assert roads.distance(0, 11) == pytest.approx(7000.0 + 2 * 7000.0 / 3)
    assert road_network("grid:2x2:500").distance(0, 3) == pytest.approx(1000.0)


def _crosses(p, q, r, s):
    def orient(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    return orient(p, q, r) * orient(p, q, s) < 0 and orient(r, s, p) * orient(r, s, q) < 0


@pytest.mark.parametrize("seed", [0, 1])
def test_a_planar_network_is_connected_and_no_two_roads_cross(seed):
    roads = road_network(f"planar:40:{seed}")
    assert roads.size == 40 and np.isfinite(roads.distances).all()
    xy = roads.nodes
    for (a, b), (c, d) in itertools.combinations(roads.edges, 2):
        if len({a, b, c, d}) == 4:
            assert not _crosses(xy[a], xy[b], xy[c], xy[d])


@pytest.mark.parametrize("spec", ["grid:0x3", "grid:3", "planar:1", "ring:5", "grid:3x3:-1", "planar:x"])
def test_bad_specs_are_refused_naming_the_roads_field(spec):
    with pytest.raises(InstanceError) as e:
        road_network(spec)
    assert e.value.field == "roads"


def test_the_generator_on_a_grid_has_no_paper_road_ends_and_says_so_in_the_name():
    inst = generate(20, 30, 2, 2, seed=5, roads="grid:6x6")
    assert inst.name == "U20G30-grid6x6-uniform-s5"
    assert len(inst.ground_indices) == 30 and inst.roads.size == 36
    again = Instance.from_dict(inst.to_dict())  # a valid instance file
    assert again.name == inst.name
    assert generate(5, 3, seed=5).name == "U5G3-uniform-s5"  # the paper's roads: names as before
    with pytest.raises(InstanceError) as e:
        generate(5, 40, roads="grid:6x6")
    assert e.value.field == "ground"


def test_generate_command_takes_roads(tmp_path, capsys):
    out = tmp_path / "i.json"
    assert main(["generate", "--tasks", "4", "--ground", "5", "--roads", "planar:12:3", "-o", str(out)]) == 0
    assert Instance.load(out).roads.size == 12
    assert main(["generate", "--tasks", "4", "--ground", "5", "--roads", "hex", "-o", str(out)]) == 2
    assert "roads" in capsys.readouterr().err
