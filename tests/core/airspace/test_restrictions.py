"""Restriction volumes as a KeepOut: the predicates, corners, time windows and the entry
check every returned path passes."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from core.airspace.checker import AirspaceChecker, Margins
from core.airspace.obstacles import ObstacleIndex
from core.airspace.restrictions import (
    SEGMENT_EXTRA_M,
    Restriction,
    VolumeKeepOut,
    active_volumes,
    entered_volumes,
    volume_holding,
)
from core.model import KeepOutVolume

BAND = KeepOutVolume(box(100, -50, 200, 50), 40.0, 80.0, "band")
GROUND = KeepOutVolume(shapely.Point(0, 300).buffer(30), 0.0, math.inf, "ground")


def test_points_keep_the_pad_sideways_under_the_floor_and_over_the_ceiling() -> None:
    keep = VolumeKeepOut([BAND], pad_m=5.0)
    pad = 5.0 + SEGMENT_EXTRA_M
    assert not keep.point_clear((150.0, 0.0, 60.0))
    assert not keep.point_clear((200.0 + pad - 0.1, 0.0, 60.0))
    assert keep.point_clear((200.0 + pad + 0.1, 0.0, 60.0))
    assert not keep.point_clear((150.0, 0.0, 40.0 - pad + 0.1))
    assert keep.point_clear((150.0, 0.0, 40.0 - pad - 0.1))
    assert keep.point_clear((150.0, 0.0, 80.0 + pad + 0.1))


@pytest.mark.parametrize(
    ("p0", "p1", "clear"),
    [
        ((0, 0, 60), (300, 0, 60), False),  # level through the band
        ((0, 0, 20), (300, 0, 20), True),  # level under the floor
        ((0, 0, 100), (300, 0, 100), True),  # level over the ceiling
        ((0, 0, 0), (300, 0, 150), False),  # a climb crossing the band inside the footprint
        ((0, 0, 0), (120, 0, 10), True),  # a climb ending under it
        ((150, 0, 0), (150, 0, 100), False),  # vertical through it
        ((150, 0, 0), (150, 0, 20), True),  # vertical, under it
        ((0, 100, 60), (300, 100, 60), True),  # beside it
    ],
)
def test_segments_are_judged_in_3d(
    p0: tuple[float, float, float], p1: tuple[float, float, float], clear: bool
) -> None:
    keep = VolumeKeepOut([BAND], pad_m=5.0)
    assert keep.segment_clear(p0, p1) is clear


def test_samples_keep_the_pad_and_unbounded_ceilings_hold_everything_above() -> None:
    keep = VolumeKeepOut([BAND, GROUND], pad_m=5.0)
    assert keep.samples_clear(np.array([[0.0, 0.0, 60.0], [300.0, 0.0, 60.0]]))
    assert not keep.samples_clear(np.array([[0.0, 0.0, 60.0], [0.0, 300.0, 499.0]]))
    assert not keep.samples_clear(np.array([[203.0, 0.0, 60.0]]))
    assert keep.samples_clear(np.array([[206.0, 0.0, 60.0]]))


def test_corners_surround_the_volumes_standing_at_the_altitude() -> None:
    keep = VolumeKeepOut([BAND, GROUND], pad_m=5.0)
    at_60 = keep.corners(60.0, 3.0)
    grown = shapely.union_all([BAND.footprint, GROUND.footprint]).buffer(5.0 + SEGMENT_EXTRA_M)
    assert at_60 and all(not grown.contains(shapely.Point(c)) for c in at_60)
    assert all(shapely.Point(c).distance(grown) >= 3.0 - 1e-6 for c in at_60)
    at_20 = keep.corners(20.0, 3.0)  # under the band: only the ground volume stands there
    assert at_20 and all(math.dist(c, (0, 300)) < 60 for c in at_20)


def test_only_volumes_near_the_leg_give_corners() -> None:
    far = KeepOutVolume(box(5000, 5000, 5100, 5100), 0.0, math.inf, "far")
    keep = VolumeKeepOut([BAND, far], pad_m=5.0, leg=((0.0, 0.0), (300.0, 0.0)))
    assert all(c[0] < 1000 for c in keep.corners(60.0, 1.0))
    assert not keep.point_clear((5050.0, 5050.0, 60.0))  # still checked


def test_crossed_by_names_what_the_straight_way_enters() -> None:
    keep = VolumeKeepOut([BAND, GROUND], pad_m=5.0)
    assert keep.crossed_by([(0, 0, 60), (300, 0, 60)]) == ["band"]
    assert keep.crossed_by([(0, 0, 30), (300, 0, 30)]) == []


def test_entered_volumes_judges_the_polyline_between_samples() -> None:
    # Two samples either side of a thin wall: neither is inside, the chord is.
    wall = KeepOutVolume(box(10, -50, 11, 50), 0.0, 100.0, "wall")
    samples = np.array([[0.0, 0.0, 50.0], [20.0, 0.0, 50.0]])
    assert entered_volumes(samples, [wall]) == ["wall"]
    assert entered_volumes(samples + np.array([0.0, 0.0, 60.0]), [wall]) == []  # over its ceiling
    assert entered_volumes(np.array([[11.0, 0.0, 50.0], [11.0, 10.0, 50.0]]), [wall]) == []


def test_entered_volumes_counts_the_ground_of_a_volume_from_the_ground() -> None:
    samples = np.array([[0.0, 300.0, 0.0]])
    assert entered_volumes(samples, [GROUND]) == ["ground"]


def test_active_volumes_widen_the_window_by_the_margin() -> None:
    later = Restriction(BAND, active_from_s=1000.0, active_until_s=2000.0)
    always = Restriction(GROUND)
    assert active_volumes([later, always], 0.0, 100.0, margin_s=60.0) == (GROUND,)
    assert active_volumes([later, always], 0.0, 950.0, margin_s=60.0) == (BAND, GROUND)
    assert active_volumes([later], 2050.0, 2100.0, margin_s=60.0) == (BAND,)
    assert active_volumes([later], 2061.0, 2100.0, margin_s=60.0) == ()
    with pytest.raises(ValueError, match="before"):
        Restriction(BAND, active_from_s=10.0, active_until_s=5.0)


def test_volume_holding_finds_a_ground_point_inside_or_within_the_pad() -> None:
    assert volume_holding(0.0, 300.0, [BAND, GROUND]) == "ground"
    assert volume_holding(0.0, 333.0, [GROUND]) is None
    assert volume_holding(0.0, 333.0, [GROUND], pad_m=5.0) == "ground"
    assert volume_holding(150.0, 0.0, [BAND]) is None  # its floor is at 40 m


_coordinate = st.floats(-150.0, 150.0, allow_nan=False)
_height = st.floats(0.0, 120.0, allow_nan=False)
_ends = st.lists(
    st.tuples(_coordinate, _coordinate, _height, _coordinate, _coordinate, _height),
    min_size=1,
    max_size=40,
)
_volumes = st.lists(
    st.tuples(
        _coordinate,
        _coordinate,
        st.floats(5.0, 40.0),
        st.sampled_from([0.0, 30.0, 50.0]),
        st.sampled_from([40.0, 80.0, math.inf]),
    ),
    min_size=1,
    max_size=8,
)


def _made(drawn: list[tuple[float, float, float, float, float]]) -> list[KeepOutVolume]:
    return [
        KeepOutVolume(shapely.Point(x, y).buffer(size, quad_segs=4), floor, ceiling, f"v{k}")
        for k, (x, y, size, floor, ceiling) in enumerate(drawn)
        if ceiling > floor
    ] or [BAND]


@settings(max_examples=60, deadline=None)
@given(_volumes, _ends, st.booleans())
def test_bulk_checks_answer_as_one_at_a_time_and_as_shapely_does_on_level_edges(
    drawn: list[tuple[float, float, float, float, float]],
    rows: list[tuple[float, float, float, float, float, float]],
    level: bool,
) -> None:
    """The bulk segment and waypoint checks (what a visibility graph asks) agree with the
    same checks one at a time, and level edges and waypoints with shapely on the footprints
    grown by the segments' pad (checked directly, volume by volume)."""
    volumes = _made(drawn)
    keep = VolumeKeepOut(volumes, pad_m=5.0)
    ends = np.asarray(rows, dtype=float)
    if level:
        ends[:, 5] = ends[:, 2]
    bulk = keep.segments_clear(ends)
    single = [keep.segment_clear(tuple(row[:3]), tuple(row[3:])) for row in ends.tolist()]
    assert bulk.tolist() == single
    points = keep.points_clear(ends[:, :3])
    assert points.tolist() == [keep.point_clear(tuple(row[:3])) for row in ends.tolist()]
    pad = 5.0 + SEGMENT_EXTRA_M
    for row, clear, point_clear in zip(ends.tolist(), bulk, points, strict=True):
        at = [v for v in volumes if v.floor_m - pad <= row[2] <= v.ceiling_m + pad]
        spot = shapely.Point(row[:2])
        assert point_clear == all(spot.distance(v.footprint) > pad + 0.5 for v in at) or any(
            abs(spot.distance(v.footprint) - pad) <= 0.5 for v in at
        )
        if level:
            line = shapely.LineString([row[:2], row[3:5]])
            distances = [line.distance(v.footprint) - pad for v in at]
            if all(abs(d) > 0.5 for d in distances):  # the pad's polygon is within 0.5 m
                assert clear == all(d > 0 for d in distances)


def test_the_checker_asks_a_bulk_keep_out_once_for_many_edges() -> None:
    """Edges and nodes checked in bulk with a restriction volume set answer as the checker's
    one-at-a-time rule does (an edge through the band, one under it, one beside it)."""
    keep = VolumeKeepOut([BAND, GROUND], pad_m=5.0)
    checker = AirspaceChecker(ObstacleIndex([]).layer(5.0), Margins.for_search(1.0, 3.0), 150.0)
    checker = AirspaceChecker(checker.layer, checker.margins, 150.0, keep_out=(keep,))
    rng = np.random.default_rng(12)
    ends = np.column_stack([rng.uniform(-100, 300, (64, 2)), rng.uniform(0, 120, 64)] * 2).reshape(
        64, 6
    )
    bulk = checker.segments_clear(ends)
    assert bulk.tolist() == [checker.segment_clear(row[:3], row[3:]) for row in ends.tolist()]
    assert 0 < int(bulk.sum()) < len(bulk)
    nodes = checker.points_clear(ends[:, :3])
    assert nodes.tolist() == [checker.point_clear(row[:3]) for row in ends.tolist()]
