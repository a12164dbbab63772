"""`coroute.roads/1`: a road network imported from a real map, with its geodetic frame and ground points.

```json
{"schema": "coroute.roads/1", "name": "Helsinki", "frame_id": "map",
 "geo": {"origin_lat": 60.171633, "origin_lon": 24.944309, "projection": "+proj=aeqd ...",
         "area": [W, S, E, N], "attribution": "Map data © OpenStreetMap contributors, ODbL 1.0 ..."},
 "roads": {"nodes": [[x, y], ...], "edges": [[a, b, length_m], ...], "shapes": [...], "node_ids": [...]},
 "ground_nodes": [3, 17, ...],
 "source": {"file": "Helsinki.osm.pbf", "bbox": null, "network": "driving"}}
```
`roads` is exactly an instance's `roads` block; `ground_nodes` are the candidate recharge stops.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..problem.errors import InputError
from ..problem.geodesy import GeoFrame, parse_geo
from ..problem.instance import parse_roads, read_json
from ..problem.roads import RoadNetwork

ROADS_SCHEMA = "coroute.roads/1"


class MapError(InputError):
    """A `coroute.roads/1` file that cannot be used; `field` names the offending part."""


@dataclass
class RoadMap:
    name: str
    roads: RoadNetwork
    geo: GeoFrame
    ground_nodes: list
    source: dict = field(default_factory=dict)
    frame_id: str = "map"

    def to_dict(self) -> dict:
        return {"schema": ROADS_SCHEMA, "name": self.name, "frame_id": self.frame_id, "geo": self.geo.to_dict(),
                "roads": self.roads.to_dict(), "ground_nodes": [int(n) for n in self.ground_nodes],
                "source": self.source}

    def save(self, path) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(self.to_dict(), separators=(",", ":")))

    @classmethod
    def load(cls, path) -> "RoadMap":
        return cls.from_dict(read_json(path, MapError, "roads"))

    @classmethod
    def from_dict(cls, data) -> "RoadMap":
        if not isinstance(data, dict):
            raise MapError("roads file", "must be a JSON object")
        if data.get("schema") != ROADS_SCHEMA:
            raise MapError("schema", f"unknown schema {data.get('schema')!r}, expected {ROADS_SCHEMA!r}")
        if "geo" not in data or data["geo"] is None:
            raise MapError("geo", "missing: a roads file needs its geodetic origin and projection")
        geo = parse_geo(data["geo"])
        if "roads" not in data:
            raise MapError("roads", "missing")
        roads = parse_roads(data["roads"])
        ground = data.get("ground_nodes")
        if not isinstance(ground, list) or not ground:
            raise MapError("ground_nodes", "must be a non-empty list of road node indices")
        for i, g in enumerate(ground):
            if isinstance(g, bool) or not isinstance(g, int) or not 0 <= g < roads.size:
                raise MapError(f"ground_nodes[{i}]", f"must be a road node index 0..{roads.size - 1}, got {g!r}")
        if len(set(ground)) != len(ground):
            raise MapError("ground_nodes", "must not repeat a node")
        if not np.isfinite(roads.distances[np.ix_(ground, ground)]).all():
            raise MapError("ground_nodes", "are not all connected by road")
        name = data.get("name", "map")
        frame_id = data.get("frame_id", "map")
        if not isinstance(name, str) or not isinstance(frame_id, str) or not frame_id:
            raise MapError("name" if not isinstance(name, str) else "frame_id", "must be a non-empty string")
        return cls(name, roads, geo, list(ground), data.get("source") or {}, frame_id)


def area_around(roads: RoadNetwork, geo: GeoFrame, margin_m: float) -> tuple:
    """(west, south, east, north) degrees covering the network's box grown by margin_m on every side."""
    lo, hi = roads.nodes.min(axis=0) - margin_m, roads.nodes.max(axis=0) + margin_m
    xs, ys = np.linspace(lo[0], hi[0], 9), np.linspace(lo[1], hi[1], 9)
    border = [(x, y) for x in xs for y in (lo[1], hi[1])] + [(x, y) for y in ys for x in (lo[0], hi[0])]
    lat_lon = np.array([geo.to_latlon(x, y) for x, y in border])
    pad = 1e-6  # degrees (about 0.1 m), so the box's own corners stay inside
    return (round(float(lat_lon[:, 1].min()) - pad, 6), round(float(lat_lon[:, 0].min()) - pad, 6),
            round(float(lat_lon[:, 1].max()) + pad, 6), round(float(lat_lon[:, 0].max()) + pad, 6))

