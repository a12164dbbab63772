"""Real road maps: import of the OpenStreetMap extract pyrosm ships (Helsinki), the local frame and
latitude/longitude, ground-point choice, scenarios on the map, and a planned mission that the
checker accepts."""
import json
import math

import numpy as np
import pytest

pytest.importorskip("pyrosm")
pytest.importorskip("pyproj")

from builders import tiny_doc  # noqa: E402
from coroute_ros.cli.main import main  # noqa: E402
from coroute_ros.maps.ground_points import k_medoids  # noqa: E402
from coroute_ros.maps.importer import bundled_extract, import_road_map  # noqa: E402
from coroute_ros.maps.osm_import import contract_chains, import_osm, largest_component, read_osm_segments  # noqa: E402
from coroute_ros.problem.geodesy import GeoFrame  # noqa: E402
from coroute_ros.maps.roads_file import MapError, RoadMap  # noqa: E402
from coroute_ros.maps.scenario import generate_on_map  # noqa: E402
from coroute_ros.problem.errors import InputError, InstanceError  # noqa: E402
from coroute_ros.problem.instance import Instance  # noqa: E402


@pytest.fixture(scope="module")
def helsinki():
    path = bundled_extract("helsinki")
    roads, geo, index = import_osm(path)
    return path, roads, geo, index


def test_import_counts_lengths_and_connectivity(helsinki):
    _, roads, geo, _ = helsinki
    # pyrosm 0.25.0's Helsinki.osm.pbf: 1437 drivable OSM nodes, contracted to the junctions and ends
    assert (roads.size, len(roads.edges)) == (162, 226)
    a, b = np.array(roads.edges).T
    straight = np.hypot(*(roads.nodes[a] - roads.nodes[b]).T)
    assert (roads.edge_lengths >= straight - 1e-9).all()
    assert (roads.edge_lengths > straight + 1).any()  # some roads bend
    assert np.isfinite(roads.distances).all()  # the largest component only: one piece
    assert roads.node_ids == sorted(roads.node_ids)  # indices ordered by OSM id: stable
    assert geo.origin_lat == pytest.approx(60.1716, abs=1e-3) and geo.origin_lon == pytest.approx(24.9443, abs=1e-3)


def test_contraction_keeps_junctions_and_the_total_road_length(helsinki):
    path, roads, geo, _ = helsinki
    lonlat, segments = read_osm_segments(path)
    kept = set(roads.node_ids)
    degree = {}
    for a, b in roads.edges:
        degree[a] = degree.get(a, 0) + 1
        degree[b] = degree.get(b, 0) + 1
    edge_set = {(min(a, b), max(a, b)) for a, b in roads.edges}
    for node, d in degree.items():
        if d == 2:  # kept only to avoid a loop or a second edge between the same two nodes
            n1, n2 = [b if a == node else a for a, b in roads.edges if node in (a, b)]
            assert (min(n1, n2), max(n1, n2)) in edge_set
    # the sum of contracted lengths is the sum of the OSM segments of the component (same frame)
    comp = {n for n in lonlat if n in kept} | {n for s in segments for n in s if n in kept}
    seg_total, seen = 0.0, set()
    adjacency = {}
    for u, v in segments:
        adjacency.setdefault(u, set()).add(v)
        adjacency.setdefault(v, set()).add(u)
    stack, component = [roads.node_ids[0]], set()
    while stack:
        n = stack.pop()
        if n not in component:
            component.add(n)
            stack.extend(adjacency[n])
    for u, v in segments:
        key = (min(u, v), max(u, v))
        if u in component and key not in seen:
            seen.add(key)
            (x0, y0), (x1, y1) = geo.to_xy(lonlat[u][1], lonlat[u][0]), geo.to_xy(lonlat[v][1], lonlat[v][0])
            seg_total += math.hypot(x1 - x0, y1 - y0)
    assert comp <= component
    assert roads.edge_lengths.sum() == pytest.approx(seg_total, rel=1e-5)


def test_road_distance_matches_geodesic_shortest_path_within_one_percent(helsinki):
    import networkx as nx
    import pyproj
    path, roads, _, _ = helsinki
    lonlat, segments = read_osm_segments(path)
    geod = pyproj.Geod(ellps="WGS84")
    g = nx.Graph()
    for u, v in segments:
        (lon0, lat0), (lon1, lat1) = lonlat[u], lonlat[v]
        g.add_edge(u, v, w=geod.inv(lon0, lat0, lon1, lat1)[2])
    i, j = np.unravel_index(np.argmax(roads.distances), roads.distances.shape)
    for a, b in ((i, j), (0, roads.size - 1), (10, 100)):
        expected = nx.dijkstra_path_length(g, roads.node_ids[a], roads.node_ids[b], weight="w")
        assert roads.distance(a, b) == pytest.approx(expected, rel=0.01)
    assert roads.distance(i, j) > 2000.0  # the far corners of the extract, through its streets


def test_imports_of_the_same_file_agree(helsinki):
    path, roads, _, _ = helsinki
    again = import_road_map(path, ground=5)
    assert again.roads.to_dict() == roads.to_dict()
    assert again.ground_nodes == import_road_map(path, ground=5).ground_nodes


def test_lat_lon_round_trip_within_a_centimetre(helsinki):
    _, roads, geo, _ = helsinki
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-9000, 9000, size=(50, 2)):
        lat, lon = geo.to_latlon(x, y)
        x2, y2 = geo.to_xy(lat, lon)
        assert math.hypot(x2 - x, y2 - y) < 0.01
    assert geo.to_xy(geo.origin_lat, geo.origin_lon) == pytest.approx((0.0, 0.0), abs=1e-6)


def test_frame_is_east_north_metres_from_the_origin():
    import pyproj
    frame = GeoFrame.around(60.17, 24.94)
    geod = pyproj.Geod(ellps="WGS84")
    lon, lat, _ = geod.fwd(24.94, 60.17, 0.0, 1000.0)  # 1 km due north
    assert frame.to_xy(lat, lon) == pytest.approx((0.0, 1000.0), abs=0.01)
    lon, lat, _ = geod.fwd(24.94, 60.17, 90.0, 2500.0)  # 2.5 km due east
    assert frame.to_xy(lat, lon) == pytest.approx((2500.0, 0.0), abs=0.01)


def test_k_medoids_on_a_line_picks_the_cluster_medians():
    pos = np.arange(10.0)
    assert k_medoids(np.abs(pos[:, None] - pos[None, :]), 2) == [2, 7]
    with pytest.raises(InputError) as e:
        k_medoids(np.zeros((3, 3)), 4)
    assert e.value.field == "--ground"


def test_contraction_of_a_loop_keeps_no_parallel_edges():
    # junction 1 with a lollipop: 0 - 1, and the loop 1 - 2 - 3 - 1 of degree-2 nodes
    adjacency = {0: {1}, 1: {0, 2, 3}, 2: {1, 3}, 3: {1, 2}}
    chains = contract_chains(adjacency, set())
    pairs = [(min(c[0], c[-1]), max(c[0], c[-1])) for c in chains]
    assert len(pairs) == len(set(pairs)) and all(a != b for a, b in pairs)
    assert sorted(pairs) == [(0, 1), (1, 2), (1, 3), (2, 3)]


def test_ground_nodes_by_osm_id_stay_road_nodes(helsinki):
    path, roads, _, _ = helsinki
    lonlat, segments = read_osm_segments(path)
    degree = {}
    for u, v in segments:
        degree[u] = degree.get(u, 0) + 1
        degree[v] = degree.get(v, 0) + 1
    component = largest_component(segments)
    mid_road = next(n for n in sorted(component) if degree[n] == 2 and n not in set(roads.node_ids))
    road_map = import_road_map(path, ground_osm_ids=[mid_road, roads.node_ids[0]])
    assert [road_map.roads.node_ids[g] for g in road_map.ground_nodes] == sorted([mid_road, roads.node_ids[0]])
    with pytest.raises(InputError) as e:
        import_road_map(path, ground_osm_ids=[1])
    assert e.value.field == "--ground-nodes"


@pytest.fixture(scope="module")
def road_map(helsinki):
    return import_road_map(helsinki[0], ground=6)


def test_scenario_on_the_map(road_map, tmp_path):
    inst = generate_on_map(road_map, 20, 6, 2, 1, "uniform", seed=4)
    assert inst.geo == road_map.geo
    w, s, e, n = road_map.geo.area
    for t in inst.tasks:
        lat, lon = inst.geo.to_latlon(t.x, t.y)
        assert s <= lat <= n and w <= lon <= e
        if t.is_ground:
            assert t.road_node in road_map.ground_nodes
    inst.save(tmp_path / "i.json")
    assert Instance.load(tmp_path / "i.json").to_dict() == inst.to_dict()
    road_map.save(tmp_path / "roads.json")
    assert RoadMap.load(tmp_path / "roads.json").to_dict() == road_map.to_dict()
    with pytest.raises(InstanceError) as e:
        generate_on_map(road_map, 20, 7)
    assert e.value.field == "ground"


def test_tasks_in_latitude_and_longitude(road_map):
    inst = generate_on_map(road_map, 3, 6, seed=1)
    doc = inst.to_dict()
    t = doc["tasks"][-1]
    lat, lon = inst.geo.to_latlon(t["x"], t["y"])
    doc["tasks"][-1] = {"id": t["id"], "kind": "aerial", "lat": lat, "lon": lon}
    again = Instance.from_dict(doc)
    assert again.positions[-1] == pytest.approx(inst.positions[-1], abs=0.01)

    def refused(task, fld, geo=True):
        d = json.loads(json.dumps(doc))
        d["tasks"][-1] = {"id": "a9", "kind": "aerial", **task}
        if not geo:
            d.pop("geo")
        with pytest.raises(InstanceError) as e:
            Instance.from_dict(d)
        assert e.value.field == fld, str(e.value)
        assert "\n" not in str(e.value)

    w, s, e, n = road_map.geo.area
    refused({"lat": n + 0.1, "lon": lon}, f"tasks[{len(doc['tasks']) - 1}].lat")  # out of the area
    refused({"lat": lat, "lon": w - 0.1}, f"tasks[{len(doc['tasks']) - 1}].lon")
    refused({"lat": 95.0, "lon": lon}, f"tasks[{len(doc['tasks']) - 1}].lat")  # not a latitude
    refused({"lat": "60N", "lon": lon}, f"tasks[{len(doc['tasks']) - 1}].lat")
    refused({"lat": lat}, f"tasks[{len(doc['tasks']) - 1}].lon")
    refused({"lat": lat, "lon": lon, "x": t["x"] + 50, "y": t["y"]}, f"tasks[{len(doc['tasks']) - 1}]")
    refused({"lat": lat, "lon": lon}, f"tasks[{len(doc['tasks']) - 1}].lat", geo=False)


@pytest.mark.parametrize("mutate,field", [
    (lambda g: g.update(origin_lat=91.0), "geo.origin_lat"),
    (lambda g: g.update(origin_lon="east"), "geo.origin_lon"),
    (lambda g: g.update(projection="+proj=nonsense"), "geo.projection"),
    (lambda g: g.update(projection="EPSG:4326"), "geo.projection"),  # degrees, not metres
    (lambda g: g.update(area=[25.0, 60.0, 24.0, 61.0]), "geo.area"),
    (lambda g: g.update(area=[1, 2, 3]), "geo.area"),
])
def test_bad_geo_blocks_are_refused_by_name(mutate, field):
    doc = tiny_doc()
    doc["geo"] = {"origin_lat": 60.17, "origin_lon": 24.94}
    Instance.from_dict(doc)  # the projection defaults to the local frame of the origin
    mutate(doc["geo"])
    with pytest.raises(InstanceError) as e:
        Instance.from_dict(doc)
    assert e.value.field == field, str(e.value)


def test_bad_roads_files_are_refused_by_name(road_map):
    d = road_map.to_dict()
    for mutate, fld in ((lambda x: x.update(schema="x"), "schema"), (lambda x: x.pop("geo"), "geo"),
                        (lambda x: x.update(ground_nodes=[10 ** 6]), "ground_nodes[0]"),
                        (lambda x: x.update(ground_nodes=[]), "ground_nodes")):
        bad = json.loads(json.dumps(d))
        mutate(bad)
        with pytest.raises(MapError) as e:
            RoadMap.from_dict(bad)
        assert e.value.field == fld


def test_cli_import_generate_plan_check(tmp_path, capsys):
    roads = tmp_path / "roads.json"
    assert main(["map", "import", "helsinki", "--ground", "5", "-o", str(roads)]) == 0
    assert "OpenStreetMap contributors" in capsys.readouterr().out
    inst, plan = tmp_path / "inst.json", tmp_path / "plan.json"
    assert main(["generate", "--map", str(roads), "--tasks", "8", "--uavs", "2", "--ugvs", "1", "--seed", "2",
                 "-o", str(inst)]) == 0
    assert main(["plan", str(inst), "--method", "drl", "--samples", "32", "-o", str(plan)]) == 0
    capsys.readouterr()
    assert main(["check", str(inst), str(plan)]) == 0
    assert "feasible" in capsys.readouterr().out
    assert main(["show", str(inst), str(plan), "-o", str(tmp_path / "routes.png")]) == 0
    assert (tmp_path / "routes.png").stat().st_size > 10_000
    assert main(["map", "import", "helsinki", "--bbox", "24.9,60.1", "-o", str(roads)]) == 2
    assert main(["map", "import", "helsinki", "--bbox", "10,10,10.001,10.001", "-o", str(tmp_path / "x.json")]) == 2
    assert main(["generate", "--map", str(roads), "--tasks", "8", "--ground", "9", "-o", str(inst)]) == 2
    err = capsys.readouterr().err
    assert "--bbox" in err and "ground" in err and "Traceback" not in err


def test_encoder_input_is_centred_on_the_paper_roads(road_map):
    from coroute_ros.learning.instance_batch import InstanceBatch, encoder_shift
    from coroute_ros.problem.generator import generate
    assert encoder_shift(generate(15, 5, 1, 1, seed=3)).tolist() == [0.0, 0.0]  # the paper's network: unchanged
    inst = generate_on_map(road_map, 10, 6, 2, 1, seed=5)
    d = inst.to_dict()  # the same mission moved 30 km east and 5 km south
    d["roads"]["nodes"] = [[x + 30000.0, y - 5000.0] for x, y in d["roads"]["nodes"]]
    d["roads"]["shapes"] = [None if s is None else [[x + 30000.0, y - 5000.0] for x, y in s]
                            for s in d["roads"]["shapes"]]
    for t in d["tasks"]:
        if t["kind"] == "aerial":
            t["x"], t["y"] = t["x"] + 30000.0, t["y"] - 5000.0
    d.pop("geo")
    moved = Instance.from_dict(d)
    a, b = InstanceBatch.from_instances([inst]), InstanceBatch.from_instances([moved])
    assert np.allclose(a.coords.numpy(), b.coords.numpy(), atol=1e-6)
    lo, hi = road_map.roads.nodes.min(axis=0), road_map.roads.nodes.max(axis=0)
    centre = ((lo + hi) / 2 + encoder_shift(inst)) / 20000.0
    assert centre.tolist() == pytest.approx([6500.0 / 20000.0, 8500.0 / 20000.0])


def test_bench_configs_on_a_map(road_map, tmp_path):
    from coroute_ros.bench.suites import Config
    path = tmp_path / "helsinki.json"
    road_map.save(path)
    config = Config(12, 6, 2, 1, map_file=str(path))
    assert config.name == "U12G6-uniform-helsinki-2-1"
    inst = config.instance(3)
    assert inst.geo == road_map.geo and inst.to_dict() == generate_on_map(road_map, 12, 6, 2, 1, seed=10003).to_dict()


def test_task_messages_in_latitude_and_longitude(road_map):
    """The planner's task messages take lat/lon on a real map; off the area or without a map they are
    refused with the field named, and nothing accepted changes."""
    from coroute_ros.mission.model import MissionModel
    from coroute_ros.planners.greedy_construct import plan_greedy_construct

    inst = generate_on_map(road_map, 8, 6, 2, 1, "uniform", seed=3)
    m = MissionModel(inst)
    m.accept(m.initial_job(), plan_greedy_construct(inst), 0.0, "greedy-construct")
    a = next(t for t in inst.tasks if not t.is_ground)
    lat, lon = inst.geo.to_latlon(a.x + 300.0, a.y)
    out = m.submit_tasks(json.dumps({"op": "add", "tasks": [{"id": "gps0", "kind": "aerial", "lat": lat, "lon": lon}]}))
    assert out == {"queued": 1, "unchanged": 0}
    (added,) = [t for c in m.pending for t in c.msg.tasks]
    assert (added.x, added.y) == pytest.approx((a.x + 300.0, a.y), abs=0.01)
    w, s, e, n = road_map.geo.area
    for task, fld in (({"lat": n + 0.5, "lon": lon}, "tasks[0].lat"), ({"lat": lat}, "tasks[0].lon"),
                      ({"lat": "north", "lon": lon}, "tasks[0].lat")):
        with pytest.raises(InputError) as err:
            m.submit_tasks(json.dumps({"op": "add", "tasks": [{"id": "gps1", "kind": "aerial", **task}]}))
        assert err.value.field == fld, str(err.value)
    assert len(m.pending) == 1
    whole = m._whole_instance(m.tasks, {}, m.team)
    assert whole.geo == inst.geo  # the plan message and the executed mission keep the map's frame


def test_the_planner_node_plans_a_scenario_on_a_map_file(road_map, tmp_path):
    rclpy = pytest.importorskip("rclpy")  # noqa: F841
    from coroute_ros.ros import interfaces
    from ros_in_process import planner_in_process

    roads = tmp_path / "helsinki.json"
    road_map.save(roads)
    params = {"method": "greedy-construct", "scenario": "U12G6-uniform-s2", "map_file": str(roads)}
    with planner_in_process(59, params, "coroute_test_map_node", follow=(interfaces.STATUS, interfaces.PLAN)) as (node,
                                                                                                                  client):
        assert client.wait_for(lambda: interfaces.PLAN in client.last, 30.0)
        plan = client.last[interfaces.PLAN]
        assert plan["instance"]["geo"] and len(plan["instance"]["tasks"]) == 12 + 6
        assert plan["instance"]["roads"]["nodes"] == road_map.roads.to_dict()["nodes"]
