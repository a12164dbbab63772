"""The local metric frame of a real map: east-north metres around a geodetic origin, and back.

The frame is PROJ's azimuthal equidistant projection centred on the origin (WGS 84): distances from
the origin are exact and, over the few tens of km a mission spans, every other distance is off by
less than 1e-5. pyproj is imported only when a frame is built, so instances without a `geo` block
never need it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from .errors import InstanceError

ODBL_ATTRIBUTION = "Map data © OpenStreetMap contributors, ODbL 1.0 (openstreetmap.org/copyright)"


def local_projection(origin_lat: float, origin_lon: float) -> str:
    """The PROJ string of the frame centred on (origin_lat, origin_lon)."""
    return (f"+proj=aeqd +lat_0={origin_lat:.7f} +lon_0={origin_lon:.7f} +x_0=0 +y_0=0 "
            "+datum=WGS84 +units=m +no_defs")


@lru_cache(maxsize=16)
def _transformers(projection: str):
    import pyproj
    crs = pyproj.CRS.from_user_input(projection)
    if not crs.is_projected:
        raise ValueError("not a projected (metric) coordinate system")
    to_xy = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    to_ll = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
    return to_xy, to_ll


@dataclass(frozen=True)
class GeoFrame:
    """The `geo` block of an instance or roads file."""

    origin_lat: float
    origin_lon: float
    projection: str
    area: tuple | None = None  # (west, south, east, north) degrees: where task positions may lie
    attribution: str | None = None

    def __post_init__(self):
        try:
            _transformers(self.projection)
        except Exception as e:  # pyproj raises its own CRSError, ValueError, ...
            raise InstanceError("geo.projection", f"not a usable projection: {str(e).splitlines()[0]}") from None

    @classmethod
    def around(cls, origin_lat: float, origin_lon: float, area=None, attribution=None) -> "GeoFrame":
        return cls(origin_lat, origin_lon, local_projection(origin_lat, origin_lon), area, attribution)

    def to_xy(self, lat: float, lon: float, fld: str = "position") -> tuple:
        """(x, y) metres of a latitude/longitude; refused (InstanceError on `fld`) outside the area."""
        for value, name, limit in ((lat, "lat", 90.0), (lon, "lon", 180.0)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InstanceError(f"{fld}.{name}", f"must be a finite number of degrees, got {value!r}")
            if abs(value) > limit:
                raise InstanceError(f"{fld}.{name}", f"must be within -{limit:g}..{limit:g} degrees, got {value}")
        if self.area is not None:
            w, s, e, n = self.area
            if not s <= lat <= n:
                raise InstanceError(f"{fld}.lat", f"{lat} is outside the map area (latitudes {s:.5f}..{n:.5f})")
            if not w <= lon <= e:
                raise InstanceError(f"{fld}.lon", f"{lon} is outside the map area (longitudes {w:.5f}..{e:.5f})")
        x, y = _transformers(self.projection)[0].transform(float(lon), float(lat))
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InstanceError(fld, f"({lat}, {lon}) cannot be converted to the map frame")
        return float(x), float(y)

    def to_latlon(self, x: float, y: float) -> tuple:
        lon, lat = _transformers(self.projection)[1].transform(float(x), float(y))
        return float(lat), float(lon)

    def to_dict(self) -> dict:
        out = {"origin_lat": self.origin_lat, "origin_lon": self.origin_lon, "projection": self.projection}
        if self.area is not None:
            out["area"] = [float(v) for v in self.area]
        if self.attribution:
            out["attribution"] = self.attribution
        return out


def parse_geo(data, prefix: str = "geo") -> GeoFrame | None:
    """The optional `geo` block; None when absent or null."""
    if data is None:
        return None
    if not isinstance(data, dict):
        raise InstanceError(prefix, "must be an object")

    def degrees(key: str, limit: float) -> float:
        v = data.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or abs(v) > limit:
            raise InstanceError(f"{prefix}.{key}", f"must be a number of degrees within -{limit:g}..{limit:g}")
        return float(v)

    lat, lon = degrees("origin_lat", 90.0), degrees("origin_lon", 180.0)
    projection = data.get("projection", local_projection(lat, lon))
    if not isinstance(projection, str) or not projection:
        raise InstanceError(f"{prefix}.projection", "must be a PROJ string")
    area = data.get("area")
    if area is not None:
        if (not isinstance(area, list) or len(area) != 4
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in area)):
            raise InstanceError(f"{prefix}.area", "must be [west, south, east, north] in degrees")
        w, s, e, n = (float(v) for v in area)
        if not (-180 <= w < e <= 180 and -90 <= s < n <= 90):
            raise InstanceError(f"{prefix}.area", f"must have west < east and south < north, got {area}")
        area = (w, s, e, n)
    attribution = data.get("attribution")
    if attribution is not None and not isinstance(attribution, str):
        raise InstanceError(f"{prefix}.attribution", "must be a string")
    return GeoFrame(lat, lon, projection, area, attribution)
