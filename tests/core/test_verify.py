"""The independent verifier: clearances known analytically, brute force, and flight limits."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity

from core.model import Building, ClearanceReport, KeepOutVolume, PlanningParams, Vehicle
from core.verify import SEARCH_RADIUS_M, PrismSet, verify_path, violations

BLOCK = Building(shapely.box(0, 0, 10, 10), 20.0, "block")
COURTYARD = Building(
    shapely.box(0, 0, 100, 100).difference(shapely.box(30, 30, 70, 70)), 30.0, "courtyard"
)


def _clearance(points: list[tuple[float, float, float]], *buildings: Building) -> float:
    report = verify_path(np.array(points, float), PrismSet(buildings), vertical_ends=True)
    return report.min_clearance_m


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((13, 5, 5), 3.0),  # 3 m beside a wall
        ((5, 5, 27), 7.0),  # above the roof
        ((13, 14, 5), 5.0),  # diagonal to a vertical edge (3-4-5)
        ((13, 5, 24), 5.0),  # diagonal to a roof edge (3-4-5)
        ((13, 14, 32), 13.0),  # diagonal to a roof corner (3-4-12)
        ((5, 5, 5), 0.0),  # inside the building
        ((5, 5, 20), 0.0),  # on the roof
    ],
)
def test_single_points(point: tuple[float, float, float], expected: float) -> None:
    report = verify_path(np.array([point], float), PrismSet([BLOCK]), vertical_ends=True)
    assert report.min_clearance_m == pytest.approx(expected, abs=1e-9)
    assert report.nearest_building_id == "block"


def test_segment_through_a_corner_between_clear_samples() -> None:
    """Both samples are 10 m from the block, but the segment between them cuts its corner."""
    assert _clearance([(0, 20, 5), (20, 0, 5)], BLOCK) == 0.0
    # Passing 1 m outside the corner (x + y = 20 + sqrt(2)).
    offset = math.sqrt(2)
    clearance = _clearance([(0, 20 + offset, 5), (20 + offset, 0, 5)], BLOCK)
    assert clearance == pytest.approx(1.0, abs=1e-9)  # level flight: exact


def test_level_flight_beside_a_wall_and_over_a_roof_is_exact() -> None:
    assert _clearance([(15, -50, 5), (15, 50, 5)], BLOCK) == pytest.approx(5.0, abs=1e-12)
    assert _clearance([(-50, 5, 25), (50, 5, 25)], BLOCK) == pytest.approx(5.0, abs=1e-12)


def test_courtyard_hole() -> None:
    # Straight down into the middle of the 40 m x 40 m courtyard: 20 m to its walls.
    assert _clearance([(50, 50, 60), (50, 50, 0)], COURTYARD) == pytest.approx(20.0, abs=1e-3)
    # Level over the courtyard, 5 m above the roof: nearest is the wall's top edge
    # 10 m across at each end: hypot(10, 5).
    assert _clearance([(40, 50, 35), (60, 50, 35)], COURTYARD) == pytest.approx(
        math.hypot(10, 5), abs=1e-9
    )
    # Across the whole building 10 m above the roof.
    assert _clearance([(-20, 50, 40), (120, 50, 40)], COURTYARD) == pytest.approx(10.0)


def test_nearest_of_several_buildings_and_search_radius() -> None:
    far = Building(shapely.box(500, 500, 510, 510), 50.0, "far")
    near = Building(shapely.box(20, -5, 30, 5), 50.0, "near")
    report = verify_path(
        np.array([(0, -100, 10), (0, 100, 10)], float),
        PrismSet([far, near, BLOCK]),
        vertical_ends=True,
    )
    assert report.min_clearance_m == pytest.approx(0.0)  # it flies through BLOCK's west wall
    assert report.nearest_building_id == "block"
    clear = verify_path(
        np.array([(-200, 0, 10), (-200, 50, 10)], float),
        PrismSet([far, near, BLOCK]),
        vertical_ends=True,
    )
    assert clear.min_clearance_m == SEARCH_RADIUS_M
    assert clear.nearest_building_id is None
    empty = verify_path(np.array([(0, 0, 10)], float), PrismSet([]), vertical_ends=True)
    assert empty.min_clearance_m == SEARCH_RADIUS_M


def test_far_buildings_change_nothing() -> None:
    rng = np.random.default_rng(5)
    corners = rng.uniform(3000, 30000, size=(5000, 2))
    city = [
        Building(shapely.box(x, y, x + 20, y + 20), 40.0, f"f{k}")
        for k, (x, y) in enumerate(corners)
    ]
    path = np.array([(-30, 5, 10), (40, 5, 10), (40, 40, 30)], float)
    alone = verify_path(path, PrismSet([BLOCK]), vertical_ends=False)
    crowded = verify_path(path, PrismSet([*city, BLOCK]), vertical_ends=False)
    assert alone == crowded


# --- brute force ----------------------------------------------------------------------------


@st.composite
def scenes(draw: st.DrawFn) -> tuple[list[Building], np.ndarray]:
    count = draw(st.integers(1, 5))
    buildings = []
    for k in range(count):
        w, d = draw(st.floats(2, 30)), draw(st.floats(2, 30))
        footprint = shapely.box(0, 0, w, d)
        if draw(st.booleans()) and min(w, d) > 6:
            footprint = footprint.difference(shapely.box(2, 2, w - 2, d - 2))  # courtyard
        footprint = affinity.rotate(footprint, draw(st.floats(0, 90)), origin="centroid")
        footprint = affinity.translate(
            footprint, draw(st.floats(-40, 40)), draw(st.floats(-40, 40))
        )
        buildings.append(Building(footprint, draw(st.floats(5, 50)), f"b{k}"))
    vertices = draw(
        st.lists(
            st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(0, 70)),
            min_size=1,
            max_size=5,
        )
    )
    return buildings, np.array(vertices, float)


def _brute_force(buildings: list[Building], vertices: np.ndarray) -> tuple[float, list[float]]:
    """Least clearance over points every 2 cm along the polyline, against every building."""
    pieces = [vertices[:1]]
    for a, b in itertools.pairwise(vertices):
        n = max(int(np.linalg.norm(b - a) / 0.02), 1)
        pieces.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    points = np.vstack(pieces)
    per_building = []
    for building in buildings:
        dh = shapely.distance(shapely.points(points[:, :2]), building.footprint)
        dv = np.maximum(points[:, 2] - building.height_m, 0.0)
        per_building.append(float(np.min(np.hypot(dh, dv))))
    return min(min(per_building), SEARCH_RADIUS_M), per_building


@settings(max_examples=200, deadline=None)
@given(scene=scenes())
def test_matches_brute_force(scene: tuple[list[Building], np.ndarray]) -> None:
    buildings, vertices = scene
    report = verify_path(vertices, PrismSet(buildings), vertical_ends=False)
    expected, per_building = _brute_force(buildings, vertices)
    # A lower bound of the true minimum, which the 2 cm brute force overestimates by <= 1 cm.
    assert report.min_clearance_m <= expected + 1e-9
    slack = 0.13 if expected < 1.0 else 0.01 + 0.008 / expected
    assert report.min_clearance_m >= expected - slack
    ranked = sorted(per_building)
    if expected < SEARCH_RADIUS_M - 1 and (len(ranked) == 1 or ranked[1] - ranked[0] > 0.3):
        assert report.nearest_building_id == buildings[per_building.index(ranked[0])].id


# --- curvature, pitch, altitude -------------------------------------------------------------


def _helix(radius: float, climb: float, step: float = 1.0) -> np.ndarray:
    """A climbing circle sampled every `step` metres of horizontal arc."""
    phi = np.arange(0, 2 * math.pi, step / radius)
    return np.column_stack(
        (radius * np.cos(phi), radius * np.sin(phi), 10 + radius * phi * math.tan(climb))
    )


def test_horizontal_curvature_and_pitch_of_a_helix() -> None:
    report = verify_path(_helix(20.0, math.radians(10)), PrismSet([]), vertical_ends=True)
    assert report.max_horizontal_curvature_per_m == pytest.approx(1 / 20, rel=1e-3)
    assert report.max_vertical_curvature_per_m == pytest.approx(0.0, abs=1e-9)
    # Pitch is measured on chords, a little shorter horizontally than the arc.
    assert report.min_pitch_deg == pytest.approx(10, abs=2e-3)
    assert report.max_pitch_deg == pytest.approx(10, abs=2e-3)


def test_vertical_curvature_of_a_pull_up() -> None:
    """A vertical arc of radius 15 m from level flight up to a 30-degree climb."""
    gamma = np.arange(0, math.radians(30), 1 / 15)
    arc = np.column_stack((15 * np.sin(gamma), np.zeros_like(gamma), 40 + 15 * (1 - np.cos(gamma))))
    report = verify_path(arc, PrismSet([]), vertical_ends=True)
    assert report.max_vertical_curvature_per_m == pytest.approx(1 / 15, rel=1e-3)
    assert report.max_horizontal_curvature_per_m == pytest.approx(0.0, abs=1e-9)
    assert 0.0 <= report.min_pitch_deg < report.max_pitch_deg < 30.0


def _hop() -> np.ndarray:
    """Vertical take-off to 30 m, 50 m level, vertical landing."""
    up = [(0, 0, z) for z in range(0, 31)]
    level = [(x, 0, 30) for x in range(1, 51)]
    down = [(50, 0, z) for z in range(29, -1, -1)]
    return np.array(up + level + down, float)


def test_vertical_ends() -> None:
    hop = _hop()
    multicopter = verify_path(hop, PrismSet([]), vertical_ends=True)
    assert (multicopter.min_pitch_deg, multicopter.max_pitch_deg) == (0.0, 0.0)
    assert multicopter.max_vertical_curvature_per_m == 0.0
    assert multicopter.max_horizontal_curvature_per_m == 0.0
    assert (multicopter.min_altitude_m, multicopter.max_altitude_m) == (0.0, 30.0)
    fixed_wing = verify_path(hop, PrismSet([]), vertical_ends=False)
    assert (fixed_wing.min_pitch_deg, fixed_wing.max_pitch_deg) == (-90.0, 90.0)
    assert fixed_wing.max_vertical_curvature_per_m == pytest.approx(math.pi / 2)
    assert fixed_wing.max_horizontal_curvature_per_m == 0.0


def test_repeated_samples_are_ignored() -> None:
    hop = _hop()
    doubled = np.repeat(hop, 2, axis=0)
    assert verify_path(doubled, PrismSet([BLOCK]), vertical_ends=True) == verify_path(
        hop, PrismSet([BLOCK]), vertical_ends=True
    )


def test_rejects_bad_samples() -> None:
    for bad in (np.zeros((0, 3)), np.zeros((3, 2)), np.array([[0, 0, math.nan]])):
        with pytest.raises(ValueError):
            verify_path(bad, PrismSet([]), vertical_ends=True)


# --- violations -----------------------------------------------------------------------------

GOOD = ClearanceReport(
    min_clearance_m=6.0,
    nearest_building_id="a",
    max_horizontal_curvature_per_m=0.1,
    max_vertical_curvature_per_m=0.1,
    min_pitch_deg=-30.0,
    max_pitch_deg=30.0,
    min_altitude_m=0.0,
    max_altitude_m=90.0,
)


def test_no_violations_at_the_limits() -> None:
    assert violations(GOOD, Vehicle(), PlanningParams()) == []
    fuzzy = GOOD.__class__(**{**GOOD.__dict__, "max_horizontal_curvature_per_m": 0.104})
    assert violations(fuzzy, Vehicle(), PlanningParams()) == []


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("min_clearance_m", 4.99, "clearance"),
        ("max_horizontal_curvature_per_m", 0.11, "horizontal curvature"),
        ("max_vertical_curvature_per_m", 0.11, "vertical curvature"),
        ("max_pitch_deg", 31.0, "climb"),
        ("min_pitch_deg", -31.0, "descent"),
        ("max_altitude_m", 90.5, "above the maximum"),
        ("min_altitude_m", -0.5, "below the ground"),
    ],
)
def test_each_violation(field: str, value: float, words: str) -> None:
    report = GOOD.__class__(**{**GOOD.__dict__, field: value})
    found = violations(report, Vehicle(), PlanningParams())
    assert len(found) == 1 and words in found[0]


def test_violations_of_a_real_path() -> None:
    report = verify_path(_hop(), PrismSet([BLOCK]), vertical_ends=False)
    found = violations(report, Vehicle(), PlanningParams())
    assert any("clearance" in f for f in found)  # take-off 0 m from the block's corner
    assert any("climb" in f for f in found) and any("descent" in f for f in found)


def test_a_vanishing_step_inside_a_building_is_not_clear() -> None:
    """Found by hypothesis: a step of 1e-262 m made the piece bound NaN, and NaN passed for
    clearance. Degenerate steps must read as their nearer end, and NaN as touching."""
    prisms = PrismSet([Building(shapely.box(0, 0, 10, 10), 20.0, "a")])
    samples = np.array([[5.0, 5.0, 0.0], [5.0, 5.0, 1e-262], [5.0, 5.0, 2e-262]])
    report = verify_path(samples, prisms, vertical_ends=True)
    assert report.min_clearance_m == 0.0
    assert report.nearest_building_id == "a"


# --- raised buildings and keep-out volumes --------------------------------------------------

BRIDGE = Building(shapely.box(0, 0, 10, 10), 20.0, "bridge", min_height_m=12.0)


@pytest.mark.parametrize(
    ("point", "expected"),
    [
        ((5, 5, 7), 5.0),  # under the floor
        ((5, 5, 12), 0.0),  # on it
        ((13, 5, 8), 5.0),  # diagonal to the floor's edge (3-4-5)
        ((13, 5, 15), 3.0),  # beside the wall
        ((5, 5, 26), 6.0),  # over the roof
    ],
)
def test_a_raised_building_is_a_prism_from_its_floor(
    point: tuple[float, float, float], expected: float
) -> None:
    report = verify_path(np.array([point], float), PrismSet([BRIDGE]), vertical_ends=True)
    assert report.min_clearance_m == pytest.approx(expected, abs=1e-9)


def test_a_climb_through_a_raised_building_is_caught_between_clear_samples() -> None:
    """Samples 6 m under the floor and 6 m over the roof: the vertical step between them runs
    through the building."""
    assert _clearance([(5, 5, 6), (5, 5, 26)], BRIDGE) == 0.0


def test_keep_out_volumes_are_measured_apart_and_kept_out_of_by_r() -> None:
    volumes = [
        KeepOutVolume(shapely.Point(100, 0).buffer(20, quad_segs=64), 30.0, math.inf, "tfr"),
    ]
    path = np.array([(60, 0, 26), (140, 0, 26)], float)
    report = verify_path(path, PrismSet([BLOCK]), vertical_ends=False, volumes=volumes)
    assert report.min_volume_clearance_m == pytest.approx(4.0, abs=1e-9)
    assert report.nearest_volume_id == "tfr"
    assert (report.min_clearance_m, report.nearest_building_id) == (SEARCH_RADIUS_M, None)
    (broken,) = violations(report, Vehicle(), PlanningParams())
    assert "keep-out volume 'tfr'" in broken
    none = verify_path(path, PrismSet([BLOCK]), vertical_ends=False)
    assert none.min_volume_clearance_m == math.inf and none.nearest_volume_id is None


@st.composite
def raised_scenes(draw: st.DrawFn) -> tuple[list[KeepOutVolume], np.ndarray]:
    """Prisms with floors and ceilings (some unlimited) and a polyline among them."""
    volumes = []
    for k in range(draw(st.integers(1, 4))):
        w, d = draw(st.floats(2, 30)), draw(st.floats(2, 30))
        footprint = affinity.translate(
            affinity.rotate(shapely.box(0, 0, w, d), draw(st.floats(0, 90)), origin="centroid"),
            draw(st.floats(-40, 40)),
            draw(st.floats(-40, 40)),
        )
        floor = draw(st.floats(0, 40))
        ceiling = draw(st.sampled_from([math.inf, floor + draw(st.floats(1, 30))]))
        volumes.append(KeepOutVolume(footprint, floor, ceiling, f"v{k}"))
    vertices = draw(
        st.lists(
            st.tuples(st.floats(-60, 60), st.floats(-60, 60), st.floats(0, 70)),
            min_size=1,
            max_size=5,
        )
    )
    return volumes, np.array(vertices, float)


@settings(max_examples=60, deadline=None)
@given(scene=raised_scenes())
def test_floors_and_ceilings_match_brute_force(
    scene: tuple[list[KeepOutVolume], np.ndarray],
) -> None:
    """The certified bound against prisms with floors: never above the 2 cm brute force, and
    close to it."""
    volumes, vertices = scene
    report = verify_path(vertices, PrismSet(), vertical_ends=False, volumes=volumes)
    pieces = [vertices[:1]]
    for a, b in itertools.pairwise(vertices):
        n = max(int(np.linalg.norm(b - a) / 0.02), 1)
        pieces.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    points = np.vstack(pieces)
    best = SEARCH_RADIUS_M
    for volume in volumes:
        dh = shapely.distance(shapely.points(points[:, :2]), volume.footprint)
        floor = volume.floor_m if volume.floor_m > 0 else -math.inf
        dv = np.maximum.reduce(
            [points[:, 2] - volume.ceiling_m, floor - points[:, 2], np.zeros(len(points))]
        )
        best = min(best, float(np.min(np.hypot(dh, dv))))
    assert report.min_volume_clearance_m <= best + 1e-9
    slack = 0.13 if best < 1.0 else 0.01 + 0.008 / best
    assert report.min_volume_clearance_m >= best - slack
