"""Import a drivable road network from an OpenStreetMap extract (.osm.pbf) with pyrosm.

Steps: read the drivable ways (pyrosm's "driving" network, every way cut at every OSM node), keep
the largest connected component, project to the local metric frame, then contract chains of
degree-2 nodes into single edges that keep their true length and their shape. Roads are treated as
two-way (the UGVs are service vehicles; docs/PROBLEM.md's road network is undirected). Nodes are ordered
by OSM node id, so the indices are the same on every import of the same file and bounding box, and
`node_ids` keeps the OSM ids themselves.
"""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from ..problem.errors import InputError
from ..problem.geodesy import ODBL_ATTRIBUTION, GeoFrame
from ..problem.roads import RoadNetwork, polyline_length

NETWORK_TYPE = "driving"
COORD_DECIMALS = 3  # millimetres: lengths are computed from the rounded points, so they stay consistent


def parse_bbox(text: str, fld: str = "--bbox") -> tuple:
    """'W,S,E,N' in degrees -> (w, s, e, n)."""
    try:
        w, s, e, n = (float(v) for v in str(text).split(","))
    except ValueError:
        raise InputError(fld, f"must be W,S,E,N in degrees, got {text!r}") from None
    if not all(math.isfinite(v) for v in (w, s, e, n)) or not (-180 <= w < e <= 180 and -90 <= s < n <= 90):
        raise InputError(fld, f"must have -180 <= W < E <= 180 and -90 <= S < N <= 90, got {text!r}")
    return w, s, e, n


def read_osm_segments(path, bbox=None) -> tuple:
    """({osm_id: (lon, lat)}, [(u, v)]) of the drivable network in an extract."""
    p = Path(path)
    if not p.is_file():
        raise InputError("FILE", f"no such OpenStreetMap extract: {path}")
    try:
        import pyrosm
    except ImportError:
        raise InputError("FILE", "importing OpenStreetMap needs pyrosm (pip install -r requirements.txt)") from None
    try:
        with warnings.catch_warnings():  # pyrosm warns of an empty area; we refuse it below, naming the field
            warnings.simplefilter("ignore", UserWarning)
            osm = pyrosm.OSM(str(p), bounding_box=list(bbox) if bbox else None)
            got = osm.get_network(network_type=NETWORK_TYPE, nodes=True)
    except Exception as e:  # pyrosm raises bare Exceptions / protobuf errors on files it cannot read
        why = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise InputError("FILE", f"cannot read {p.name} as an OpenStreetMap extract: {why}") from None
    if got is None or got[0] is None or len(got[1]) == 0:
        where = " inside the bounding box" if bbox else ""
        raise InputError("--bbox" if bbox else "FILE", f"no drivable roads in {p.name}{where}")
    nodes, edges = got
    lonlat = dict(zip(nodes["id"].astype(np.int64).tolist(), zip(nodes["lon"].tolist(), nodes["lat"].tolist())))
    segments = [(int(u), int(v)) for u, v in zip(edges["u"].tolist(), edges["v"].tolist())
                if u != v and u in lonlat and v in lonlat]
    return lonlat, segments


def largest_component(segments: list) -> set:
    import networkx as nx
    g = nx.Graph()
    g.add_edges_from(segments)
    return max(nx.connected_components(g), key=lambda c: (len(c), -min(c)))


def contract_chains(adjacency: dict, keep: set) -> list:
    """Chains between kept nodes: [(a, [a, ..., b])] with every node strictly inside of degree 2.

    Degree-2 nodes are dropped, except where dropping them would make a loop or a second edge between
    the same two nodes: then the chain's middle node is kept too, and the walk is redone.
    """
    keep = set(keep) | {n for n, nb in adjacency.items() if len(nb) != 2}
    while True:
        chains, seen_pairs, seen_steps, split = [], set(), set(), set()
        starts = sorted(keep) or [min(adjacency)]  # a component that is one pure cycle keeps one node
        keep |= set(starts[:1])
        for a in starts:
            for nb in sorted(adjacency[a]):
                if (a, nb) in seen_steps:
                    continue
                chain = [a, nb]
                while chain[-1] not in keep:
                    prev, cur = chain[-2], chain[-1]
                    chain.append(next(n for n in adjacency[cur] if n != prev))
                for x, y in zip(chain, chain[1:]):
                    seen_steps.update(((x, y), (y, x)))
                pair = (min(chain[0], chain[-1]), max(chain[0], chain[-1]))
                if chain[0] == chain[-1] or pair in seen_pairs:
                    inner = chain[1:-1]
                    if not inner:
                        continue  # a second direct segment between the same two nodes: already have it
                    split.add(inner[len(inner) // 2])
                    if chain[0] == chain[-1] and len(inner) > 1:
                        split.add(inner[len(inner) // 2 - 1])
                seen_pairs.add(pair)
                chains.append(chain)
        # edges left unwalked belong to pure cycles of degree-2 nodes away from every kept node
        rest = {n for n in adjacency if any((n, m) not in seen_steps for m in adjacency[n])}
        if not split and not rest:
            return chains
        keep |= split | ({min(rest)} if rest else set())


def import_osm(path, bbox=None, keep_ids=()) -> tuple:
    """(RoadNetwork in the local frame, GeoFrame, {osm_id: node index}) of an extract's drivable roads.

    `keep_ids`: OSM node ids that must stay road nodes (e.g. chosen ground points), never contracted.
    """
    lonlat, segments = read_osm_segments(path, bbox)
    component = largest_component(segments)
    for osm_id in keep_ids:
        if osm_id not in component:
            raise InputError("--ground-nodes", f"OSM node {osm_id} is not on the largest connected drivable network")
    adjacency: dict = {}
    for u, v in segments:
        if u in component:
            adjacency.setdefault(u, set()).add(v)
            adjacency.setdefault(v, set()).add(u)
    lons = np.array([lonlat[n][0] for n in component])
    lats = np.array([lonlat[n][1] for n in component])
    origin_lat = round(float(lats.min() + lats.max()) / 2, 6)
    origin_lon = round(float(lons.min() + lons.max()) / 2, 6)
    geo = GeoFrame.around(origin_lat, origin_lon, attribution=ODBL_ATTRIBUTION)
    ids = sorted(component)
    xy = {n: tuple(round(c, COORD_DECIMALS) for c in geo.to_xy(lonlat[n][1], lonlat[n][0])) for n in ids}
    chains = contract_chains(adjacency, set(keep_ids))
    kept = sorted({c[0] for c in chains} | {c[-1] for c in chains})
    index = {n: i for i, n in enumerate(kept)}
    chains.sort(key=lambda c: (index[min(c[0], c[-1])], index[max(c[0], c[-1])]))
    edges, lengths, shapes = [], [], []
    for chain in chains:
        if index[chain[0]] > index[chain[-1]]:
            chain = chain[::-1]
        line = np.array([xy[n] for n in chain])
        edges.append((index[chain[0]], index[chain[-1]]))
        # rounded up, so no road is ever shorter than the straight line between its ends
        lengths.append(math.ceil(polyline_length(line) * 10 ** COORD_DECIMALS) / 10 ** COORD_DECIMALS)
        shapes.append(line[1:-1].tolist() or None)
    roads = RoadNetwork(np.array([xy[n] for n in kept]), edges, lengths, shapes, kept)
    return roads, geo, index
