"""Load the real building files of ../shared/data into core Buildings in local metres.

Tests that use them skip cleanly where the folder is absent (a fresh machine)."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest
import shapely
from pyproj import Transformer
from shapely.geometry import MultiPolygon, Polygon, shape

from core.model import Building

SHARED_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def shared_file(name: str) -> Path:
    path = SHARED_DATA / name
    if not path.exists():
        pytest.skip(f"{path} is not available")
    return path


@cache
def load_buildings(
    name: str, height_property: str, default_height_m: float
) -> tuple[tuple[Building, ...], Transformer]:
    """Buildings of a GeoJSON file, projected azimuthal-equidistant about the file's centre.
    Invalid outlines are repaired; a missing height takes `default_height_m`."""
    features = json.loads(shared_file(name).read_text())["features"]
    geometries = [shape(f["geometry"]) for f in features]
    lon0, lat0 = shapely.union_all([g.envelope for g in geometries]).centroid.coords[0]
    to_local = Transformer.from_crs(
        "EPSG:4326", f"+proj=aeqd +lat_0={lat0} +lon_0={lon0} +datum=WGS84 +units=m", always_xy=True
    )
    buildings = []
    for index, (feature, geometry) in enumerate(zip(features, geometries, strict=True)):
        local = shapely.transform(geometry, lambda xy: _project(to_local, xy))
        local = shapely.make_valid(local)
        polygons = [
            g
            for g in getattr(local, "geoms", [local])
            if isinstance(g, Polygon) and not g.is_empty and g.area > 0.01
        ]
        if not polygons:
            continue
        footprint: Polygon | MultiPolygon = (
            polygons[0] if len(polygons) == 1 else MultiPolygon(polygons)
        )
        if not shapely.is_valid(footprint):
            footprint = footprint.buffer(0)
        height = feature["properties"].get(height_property)
        height_m = float(height) if height not in (None, "") else default_height_m
        if height_m <= 0:
            height_m = default_height_m
        buildings.append(Building(footprint, height_m, str(index)))
    return tuple(buildings), to_local


def _project(transformer: Transformer, xy):  # type: ignore[no-untyped-def]
    import numpy as np

    x, y = transformer.transform(xy[:, 0], xy[:, 1])
    return np.column_stack([x, y])
