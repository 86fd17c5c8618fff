"""Envelopes enclose the footprint grown by the safety distance, and are not much larger.

Containment is checked independently of the fitting code: on dense samples of the grown
footprint's boundary, and by the distance from every footprint vertex to a finely polygonised
ellipse boundary (a polygon inscribed in the ellipse, so that distance never overstates the
true margin).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import MultiPolygon, Polygon

from core.airspace.envelope import Envelope, fit_envelope, fit_envelopes
from core.model import Building
from tests.support.cities import SHARED_DATA


def _ellipse_ring(e: Envelope, count: int = 8192) -> np.ndarray:
    theta = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    c, s = math.cos(e.angle_rad), math.sin(e.angle_rad)
    u, v = e.semi_major_m * np.cos(theta), e.semi_minor_m * np.sin(theta)
    return np.column_stack((e.center_x_m + u * c - v * s, e.center_y_m + u * s + v * c))


def _margin(e: Envelope, footprint: Polygon | MultiPolygon) -> float:
    """Least distance from the footprint to the ellipse boundary (a lower bound: the
    polygonised boundary lies inside the ellipse, by at most its chords' sag, which is added
    back so the bound is not stricter than the ellipse itself)."""
    count = 8192
    ring = shapely.LinearRing(_ellipse_ring(e, count))
    assert shapely.contains(shapely.Polygon(ring), footprint)
    vertices = shapely.points(shapely.get_coordinates(footprint))
    sag = e.semi_major_m * (1.0 - math.cos(math.pi / count))
    return float(shapely.distance(vertices, ring).min()) + sag


def _assert_encloses(footprint: Polygon | MultiPolygon, r: float) -> Envelope:
    e = fit_envelope(Building(footprint, 30.0, "t"), r)
    _check_envelope(e, footprint, r)
    return e


def _check_envelope(e: Envelope, footprint: Polygon | MultiPolygon, r: float) -> None:
    assert e.semi_major_m >= e.semi_minor_m > 0
    assert -math.pi / 2 < e.angle_rad <= math.pi / 2
    grown = footprint.buffer(r, quad_segs=64)
    boundary = shapely.get_coordinates(shapely.segmentize(grown.boundary, r / 8))
    assert e.contains_xy(boundary[:, 0], boundary[:, 1]).all()
    assert _margin(e, footprint) >= r * (1 - 1e-9)


# --- footprint strategies -------------------------------------------------------------------

coordinate = st.floats(-2000.0, 2000.0)
safety = st.floats(0.5, 20.0)
angle = st.floats(0.0, 180.0)


@st.composite
def rectangles(draw: st.DrawFn) -> Polygon:
    length = draw(st.floats(0.5, 300.0))
    aspect = draw(st.floats(1.0, 40.0))
    box = shapely.box(0.0, 0.0, length, length / aspect)
    return _place(draw, box)


@st.composite
def convex_polygons(draw: st.DrawFn) -> Polygon:
    points = draw(
        st.lists(st.tuples(st.floats(0, 150), st.floats(0, 150)), min_size=3, max_size=20)
    )
    hull = shapely.multipoints(points).convex_hull
    if not isinstance(hull, Polygon) or hull.area < 1.0:
        hull = shapely.box(0, 0, 20, 3)
    return _place(draw, hull)


@st.composite
def star_polygons(draw: st.DrawFn) -> Polygon:
    """Concave: a star-shaped polygon with random radii."""
    count = draw(st.integers(5, 24))
    radii = draw(st.lists(st.floats(2.0, 80.0), min_size=count, max_size=count))
    theta = np.linspace(0, 2 * math.pi, count, endpoint=False)
    star = Polygon(np.column_stack((np.cos(theta), np.sin(theta))) * np.array(radii)[:, None])
    return _place(draw, star)


@st.composite
def courtyards(draw: st.DrawFn) -> Polygon:
    outer = draw(rectangles())
    factor = draw(st.floats(0.2, 0.8))
    hole = affinity.scale(outer, factor, factor, origin="centroid")
    result = outer.difference(hole)
    assert isinstance(result, Polygon) and len(result.interiors) == 1
    return result


@st.composite
def multipolygons(draw: st.DrawFn) -> MultiPolygon:
    a = draw(rectangles())
    b = draw(star_polygons())
    b = affinity.translate(b, a.bounds[2] - b.bounds[0] + draw(st.floats(1.0, 100.0)), 0.0)
    return MultiPolygon([a, b])


def _place(draw: st.DrawFn, geometry: Polygon) -> Polygon:
    rotated = affinity.rotate(geometry, draw(angle), origin="centroid")
    placed = affinity.translate(rotated, draw(coordinate), draw(coordinate))
    assert isinstance(placed, Polygon)
    return placed


footprints = st.one_of(
    rectangles(), convex_polygons(), star_polygons(), courtyards(), multipolygons()
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(footprint=footprints, r=safety)
def test_envelope_encloses_grown_footprint(footprint: Polygon | MultiPolygon, r: float) -> None:
    _assert_encloses(footprint, r)


# --- named cases ----------------------------------------------------------------------------


def test_notes_counter_example_100_by_10_block() -> None:
    """../shared/NOTES.md: the paper's fit cuts the corners of a 100 m x 10 m block; scaling by
    sqrt(2) and adding r leaves only about 4 m at the corners; ours keeps r = 5 m."""
    block, r = shapely.box(-50, -5, 50, 5), 5.0
    naive = Envelope("naive", 0, 0, 50 + r, 5 + r, 0.0, 30.0, r)
    corners = shapely.get_coordinates(block)
    assert not naive.contains_xy(corners[:, 0], corners[:, 1]).all()
    scaled = Envelope("sqrt2", 0, 0, 50 * math.sqrt(2) + r, 5 * math.sqrt(2) + r, 0.0, 30.0, r)
    assert scaled.contains_xy(corners[:, 0], corners[:, 1]).all()
    assert 3.8 < _margin(scaled, block) < 4.2  # under r: unsafe
    ours = _assert_encloses(block, r)
    assert _margin(ours, block) >= r


def test_holes_and_parts_do_not_matter() -> None:
    outer = shapely.box(0, 0, 100, 60)
    with_hole = outer.difference(shapely.box(30, 20, 70, 40))
    a = fit_envelope(Building(outer, 20.0), 5.0)
    b = fit_envelope(Building(with_hole, 20.0), 5.0)
    assert a.semi_major_m == pytest.approx(b.semi_major_m)
    assert a.semi_minor_m == pytest.approx(b.semi_minor_m)
    parts = MultiPolygon([shapely.box(0, 0, 10, 10), shapely.box(200, 0, 210, 10)])
    _assert_encloses(parts, 5.0)


@pytest.mark.parametrize(
    "footprint",
    [
        shapely.box(0, 0, 0.05, 0.05),  # tiny
        affinity.rotate(shapely.box(0, 0, 200, 1e-3), 33),  # a sliver: nearly collinear hull
        Polygon([(0, 0), (100, 0), (50, 1e-4)]),  # almost collinear triangle
        affinity.translate(shapely.box(0, 0, 30, 20), 3.9e5, 5.7e6),  # UTM-sized coordinates
    ],
)
def test_degenerate_footprints(footprint: Polygon) -> None:
    _assert_encloses(footprint, 2.0)


def test_cylinder_envelope_is_nearly_the_grown_circle() -> None:
    circle = shapely.Point(10, -4).buffer(20.0, quad_segs=16)
    e = _assert_encloses(circle, 5.0)
    assert e.semi_major_m == pytest.approx(25.0, rel=2e-3)
    assert e.semi_minor_m == pytest.approx(25.0, rel=2e-3)
    assert (e.center_x_m, e.center_y_m) == pytest.approx((10, -4), abs=0.05)


@pytest.mark.parametrize(
    ("length", "width", "r"),
    [(100, 10, 5), (60, 40, 5), (200, 20, 2), (30, 30, 10), (100, 10, 0.01)],
)
def test_area_efficiency_on_rectangles(length: float, width: float, r: float) -> None:
    """Ours is within 2 % of the optimum, which by symmetry is an axis-aligned ellipse centred
    on the block (found here by brute force over its semi-major axis); smaller than the safe
    naive fit (sqrt(2) times the grown block's half sides), which is optimal only as r -> 0;
    and at most 25 % larger than the paper's unsafe sqrt(2)-then-add-r fit."""
    block = affinity.rotate(shapely.box(0, 0, length, width), 27, origin=(0, 0))
    ours = _assert_encloses(block, r)
    area = math.pi * ours.semi_major_m * ours.semi_minor_m

    # Corner arcs of the grown block in its own frame (they carry every extreme point).
    theta = np.linspace(0, math.pi / 2, 2000)
    arc = np.column_stack((length / 2 + r * np.cos(theta), width / 2 + r * np.sin(theta)))
    majors = np.linspace(arc[:, 0].max() * 1.0001, arc[:, 0].max() * 3, 20000)
    minors = np.max(arc[None, :, 1] / np.sqrt(1 - (arc[None, :, 0] / majors[:, None]) ** 2), axis=1)
    optimum = math.pi * float(np.min(majors * minors))
    assert optimum * 0.999 <= area <= optimum * 1.02

    safe_naive = math.pi * 2 * (length / 2 + r) * (width / 2 + r)
    assert area <= safe_naive * (1.02 if r < 1 else 1.0)  # equal to the optimum as r -> 0
    unsafe_naive = math.pi * (length / 2 * math.sqrt(2) + r) * (width / 2 * math.sqrt(2) + r)
    assert area <= unsafe_naive * 1.25


def test_top_contains_and_cap() -> None:
    e = fit_envelope(Building(shapely.box(-20, -10, 20, 10), 40.0, "b"), 5.0)
    assert e.top_m == 45.0
    assert e.contains(
        np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.0]), np.array([0.0, 44.9, 45.0])
    ).tolist() == [True, True, False]
    x = np.array([0.0, 0.0, 0.95 * e.semi_major_m])
    cap = e.cap_contains(x, np.zeros(3), np.array([44.0, 46.0, 42.0]))
    assert cap.tolist() == [True, False, False]  # at the rim the cap is far thinner than r


def test_rejects_bad_safety_distance() -> None:
    building = Building(shapely.box(0, 0, 10, 10), 10.0)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            fit_envelope(building, bad)


# --- batches ----------------------------------------------------------------------------------


@st.composite
def cylinders(draw: st.DrawFn) -> Polygon:
    circle = shapely.Point(0, 0).buffer(
        draw(st.floats(1.0, 60.0)), quad_segs=draw(st.integers(2, 32))
    )
    assert isinstance(circle, Polygon)
    return _place(draw, circle)


@st.composite
def slivers(draw: st.DrawFn) -> Polygon:
    length = draw(st.floats(1.0, 300.0))
    return _place(draw, shapely.box(0.0, 0.0, length, length * draw(st.floats(1e-5, 1e-2))))


@st.composite
def city_footprints(draw: st.DrawFn) -> Polygon | MultiPolygon:
    """Any footprint, moved to city-scale coordinates (about 1e5 m from the origin)."""
    footprint = draw(st.one_of(footprints, cylinders(), slivers()))
    if draw(st.booleans()):
        footprint = affinity.translate(
            footprint, draw(st.floats(-2e5, 2e5)), draw(st.floats(-2e5, 2e5))
        )
    assert isinstance(footprint, (Polygon, MultiPolygon))
    return footprint


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(batch=st.lists(city_footprints(), min_size=1, max_size=12), r=safety)
def test_batch_encloses_every_grown_footprint_and_equals_single_fits(
    batch: list[Polygon | MultiPolygon], r: float
) -> None:
    buildings = [Building(f, 10.0 + i, f"b{i}") for i, f in enumerate(batch)]
    envelopes = fit_envelopes(buildings, r)
    assert [e.building_id for e in envelopes] == [b.id for b in buildings]
    assert [e.roof_m for e in envelopes] == [b.height_m for b in buildings]
    for envelope, footprint in zip(envelopes, batch, strict=True):
        _check_envelope(envelope, footprint, r)
    # A building's envelope depends on it alone, to the last bit.
    assert envelopes == [fit_envelope(b, r) for b in buildings]
    assert fit_envelopes(buildings[::-1], r) == envelopes[::-1]


def test_empty_batch_and_bad_safety_distance() -> None:
    assert fit_envelopes([], 5.0) == []
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            fit_envelopes([], bad)


def test_batch_larger_than_a_chunk() -> None:
    """Batches are fitted in chunks; the result must not depend on where they are cut."""
    boxes = [
        affinity.rotate(shapely.box(0, 0, 10 + i % 37, 5 + i % 11), i, origin=(0, 0))
        for i in range(5000)
    ]
    buildings = [Building(b, 20.0, str(i)) for i, b in enumerate(boxes)]
    envelopes = fit_envelopes(buildings, 3.0)
    for i in (0, 2047, 2048, 4095, 4096, 4999):
        assert envelopes[i] == fit_envelope(buildings[i], 3.0)


# --- real city --------------------------------------------------------------------------------

TOKYO = SHARED_DATA / "tokyo-marunouchi-buildings.geojson"


def _tokyo_footprints() -> list[Polygon | MultiPolygon]:
    """Marunouchi's outlines in local metres (equirectangular about the mean vertex), invalid
    ones repaired with make_valid and kept if still polygonal."""
    features = json.loads(TOKYO.read_text())["features"]
    shapes = np.array([shapely.geometry.shape(f["geometry"]) for f in features])
    lon0, lat0 = shapely.get_coordinates(shapes).mean(axis=0)
    metres = math.radians(1.0) * 6_371_008.8
    shapes = shapely.transform(
        shapes,
        lambda c: np.column_stack(
            ((c[:, 0] - lon0) * metres * math.cos(math.radians(lat0)), (c[:, 1] - lat0) * metres)
        ),
    )
    invalid = ~shapely.is_valid(shapes)
    shapes[invalid] = shapely.make_valid(shapes[invalid])
    return [s for s in shapes if isinstance(s, (Polygon, MultiPolygon)) and s.area > 0]


@pytest.mark.skipif(not TOKYO.exists(), reason="../shared/data is absent")
def test_tokyo_marunouchi_envelopes_enclose_grown_footprints() -> None:
    """Every building: the vertices of its footprint buffered by r = 5 m (on the true grown
    boundary) are inside its envelope; a sample of 500 gets the full checks above."""
    r = 5.0
    footprints = _tokyo_footprints()
    assert len(footprints) > 9000
    envelopes = fit_envelopes([Building(f, 20.0, str(i)) for i, f in enumerate(footprints)], r)
    grown = shapely.buffer(np.array(footprints, dtype=object), r, quad_segs=8)
    points, owner = shapely.get_coordinates(shapely.boundary(grown), return_index=True)
    field = np.array(
        [
            [
                e.center_x_m,
                e.center_y_m,
                e.semi_major_m,
                e.semi_minor_m,
                math.cos(e.angle_rad),
                math.sin(e.angle_rad),
            ]
            for e in envelopes
        ]
    )
    cx, cy, a, b, cos_a, sin_a = field[owner].T
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    level = ((dx * cos_a + dy * sin_a) / a) ** 2 + ((dy * cos_a - dx * sin_a) / b) ** 2
    assert level.max() <= 1.0
    sample = np.random.default_rng(7).choice(len(footprints), 500, replace=False)
    for i in sample:
        _check_envelope(envelopes[i], footprints[i], r)
