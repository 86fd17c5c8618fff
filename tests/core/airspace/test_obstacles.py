"""The obstacle index's fast paths (grids per roof-height band, scalar and vectorised narrow
phases, split footprints) must find exactly what a brute-force pass over every envelope finds."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import Point, box

from core.airspace.obstacles import ObstacleIndex
from core.model import Building

CHECKS = settings(max_examples=60, deadline=None, derandomize=True)


@st.composite
def cities(draw: st.DrawFn) -> list[Building]:
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    buildings = []
    for i in range(draw(st.integers(1, 40))):
        cx, cy = rng.uniform(-500, 500, 2)
        if rng.random() < 0.3:
            shape = Point(cx, cy).buffer(rng.uniform(3, 40))
        elif rng.random() < 0.5:
            # long and L-shaped blocks get split into several envelopes
            w, h = rng.uniform(5, 30), rng.uniform(60, 250)
            shape = box(cx, cy, cx + w, cy + h).union(box(cx, cy, cx + h, cy + w))
        else:
            shape = box(cx, cy, cx + rng.uniform(5, 80), cy + rng.uniform(5, 80))
        shape = affinity.rotate(shape, rng.uniform(0, 180), origin="centroid")
        buildings.append(Building(shape, float(rng.uniform(5, 150)), f"b{i}"))
    return buildings


coordinate = st.floats(-700, 700)
height = st.floats(0, 180)


@CHECKS
@given(
    cities(),
    st.lists(
        st.tuples(coordinate, coordinate, height, coordinate, coordinate, height),
        min_size=1,
        max_size=8,
    ),
    st.sampled_from([0.0, 2.0, 10.0]),
)
def test_segment_queries_match_brute_force(buildings, segments, grow) -> None:  # type: ignore[no-untyped-def]
    layer = ObstacleIndex(buildings).layer(5.0)
    everything = list(range(len(layer)))
    for x0, y0, z0, x1, y1, z1 in segments:
        p0, p1 = (x0, y0, z0), (x1, y1, z1)
        fast = layer.segment_conflicts(p0, p1, grow, 1.0)
        brute = layer.segment_conflicts(p0, p1, grow, 1.0, only=everything)
        assert [h.envelope for h in fast] == [h.envelope for h in brute]
        np.testing.assert_allclose([h.entry_t for h in fast], [h.entry_t for h in brute])


@CHECKS
@given(
    cities(),
    st.lists(st.tuples(coordinate, coordinate, height), min_size=1, max_size=20),
    st.sampled_from([0.0, 3.0]),
)
def test_point_queries_match_brute_force(buildings, points, grow) -> None:  # type: ignore[no-untyped-def]
    layer = ObstacleIndex(buildings).layer(5.0)
    samples = np.asarray(points, dtype=float)
    for x, y, z in points:
        u = ((x - layer.cx) * layer.cos + (y - layer.cy) * layer.sin) / (layer.a + grow)
        v = (-(x - layer.cx) * layer.sin + (y - layer.cy) * layer.cos) / (layer.b + grow)
        brute = np.flatnonzero((u * u + v * v < 1.0) & (z < layer.top + 1.0))
        assert sorted(layer.containing((x, y, z), grow, 1.0)) == brute.tolist()
    first = layer.first_point_conflict(samples, grow, 1.0)
    inside = [i for i, (x, y, z) in enumerate(points) if layer.containing((x, y, z), grow, 1.0)]
    assert (first[0] if first else None) == (inside[0] if inside else None)


@CHECKS
@given(cities())
def test_envelopes_cover_every_footprint_grown_by_r(buildings) -> None:  # type: ignore[no-untyped-def]
    layer = ObstacleIndex(buildings).layer(5.0)
    for index, building in enumerate(buildings):
        parts = [layer.parts[e] for e in np.flatnonzero(layer.owner == index)]
        assert shapely.union_all(parts).symmetric_difference(building.footprint).area < 1e-6
        grown = building.footprint.buffer(5.0, quad_segs=32)
        xy = shapely.get_coordinates(shapely.segmentize(grown.exterior, 1.0))
        covered = np.zeros(len(xy), dtype=bool)
        for e in np.flatnonzero(layer.owner == index):
            covered |= layer.envelopes[e].contains_xy(xy[:, 0], xy[:, 1])
        assert covered.all()
