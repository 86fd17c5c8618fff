"""The second check on python-fcl: known answers, each engine catching what the other misses
when fed wrongly, agreement with the shapely verifier on random cities, and its wiring."""

from __future__ import annotations

import itertools
import math
from concurrent.futures import ThreadPoolExecutor

import fcl
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity

from core.airspace.obstacles import ObstacleIndex
from core.leg import flyable
from core.leg.planner import plan_leg
from core.model import (
    Building,
    KeepOutVolume,
    LegResult,
    PlanningParams,
    UnsafePathError,
    Vehicle,
)
from core.verify import PrismSet, verify_path
from core.verify_fcl import (
    MERGE_TOLERANCE_M,
    _convex_pieces,
    _prism_geometry,
    _straight_runs,
    fcl_check,
    fcl_scene_for,
    fcl_violations,
    swept_capsules,
)

R = 5.0
BLOCK = Building(shapely.box(0, 0, 10, 10), 20.0, "block")
L_SHAPE = Building(
    shapely.Polygon([(0, 0), (40, 0), (40, 10), (10, 10), (10, 40), (0, 40)]), 30.0, "L"
)
BRIDGE = Building(shapely.box(100, 0, 110, 30), 20.0, "bridge", min_height_m=12.0)


def _path(*points: tuple[float, float, float]) -> np.ndarray:
    return np.array(points, dtype=float)


def _shapely_clear(path: np.ndarray, prisms: PrismSet, volumes: list[KeepOutVolume]) -> float:
    report = verify_path(path, prisms, vertical_ends=False, volumes=volumes)
    return min(report.min_clearance_m, report.min_volume_clearance_m)


@pytest.mark.parametrize(
    ("path", "clearance"),
    [
        (_path((15, -20, 5), (15, 30, 5)), 5.0),  # beside a wall
        (_path((-20, 5, 25), (30, 5, 25)), 5.0),  # over the roof
        (_path((13, 14, 5), (13, 14, 5)), 5.0),  # a point, diagonal to a vertical edge
        (_path((13, 5, 24), (13, 5, 24)), 5.0),  # a point, diagonal to the roof edge
        # Past the vertical edge at (10, 10) on the diagonal x + y = 20 + 5 sqrt(2).
        (_path((-10, 30 + 5 * math.sqrt(2), 5), (30 + 5 * math.sqrt(2), -10, 5)), 5.0),
    ],
)
@pytest.mark.parametrize("offset", [-0.01, 0.01])
def test_the_tube_of_radius_r_against_a_block(
    path: np.ndarray, clearance: float, offset: float
) -> None:
    """At r + 1 cm the path is clear, at r - 1 cm it meets the block: the boundary is r."""
    prisms = PrismSet([BLOCK])
    radius = clearance - offset
    report = fcl_check(path, prisms, radius)
    assert report.clear is (offset > 0)
    assert report.obstacle_id == (None if offset > 0 else "block")


@pytest.mark.parametrize(
    ("z", "clear"),
    [(6.5, True), (7.5, False), (25.5, True), (24.5, False), (15.0, False)],
)
def test_a_bridge_is_free_under_its_floor_with_clearance(z: float, clear: bool) -> None:
    """Under the 12 m floor with more than r to spare is clear, as is over the 20 m roof;
    both engines say so."""
    path = _path((90, 15, z), (120, 15, z))
    prisms = PrismSet([BRIDGE])
    assert fcl_check(path, prisms, R).clear is clear
    assert (verify_path(path, prisms, vertical_ends=False).min_clearance_m >= R) is clear


def test_a_concave_block_is_not_judged_by_its_hull() -> None:
    """Through the L's notch 6 m from both inner walls: clear for both engines; a scene that
    gives FCL the L as one Convex (judged by its support function, its hull) would refuse it;
    4 m from the inner corner both refuse."""
    prisms = PrismSet([L_SHAPE])
    notch = _path((16, 16, 10), (40, 40, 10))
    assert fcl_check(notch, prisms, R).clear
    assert verify_path(notch, prisms, vertical_ends=False).min_clearance_m == pytest.approx(6.0)
    pieces, _owners = _convex_pieces([L_SHAPE.footprint])
    assert len(pieces) == 4  # six vertices, four triangles

    outline = np.asarray(L_SHAPE.footprint.exterior.coords)[:-1]
    geometry, transform = _prism_geometry(outline, 0.0, 30.0)
    as_one_convex = fcl.CollisionObject(geometry, transform)
    (capsule,) = swept_capsules(notch, R)
    assert fcl.collide(as_one_convex, capsule) > 0

    too_close = _path((12.5, 12.5, 10), (40, 40, 10))
    assert not fcl_check(too_close, prisms, R).clear
    assert verify_path(too_close, prisms, vertical_ends=False).min_clearance_m < R


def test_capsules_catch_a_corner_cut_between_clear_samples() -> None:
    """Two samples 12 m from the block, the chord between them 2 m from its corner: balls at
    the samples (the FCL check fed the samples only) miss it, and so does the shapely verifier
    fed each sample alone; the capsules and the shapely verifier fed the path do not."""
    d = 10 + 2 / math.sqrt(2)  # the chord x + y = 20 + 2 sqrt(2) passes (10, 10) at 2 m
    path = _path((0, 2 * d - 0, 5), (2 * d, 0, 5))
    prisms = PrismSet([BLOCK])
    spheres = fcl.DynamicAABBTreeCollisionManager()
    spheres.registerObjects([fcl.CollisionObject(fcl.Sphere(R), fcl.Transform(p)) for p in path])
    spheres.setup()
    assert fcl_scene_for(prisms).contact(spheres) is None
    alone = [verify_path(p[None, :], prisms, vertical_ends=False).min_clearance_m for p in path]
    assert min(alone) > R
    assert fcl_check(path, prisms, R).obstacle_id == "block"
    assert verify_path(path, prisms, vertical_ends=False).min_clearance_m == pytest.approx(2.0)


def test_solid_pieces_catch_a_path_wholly_inside_a_building() -> None:
    """A triangle mesh (FCL's BVHModel) is a surface: a path inside a 200 m block meets no
    triangle. The solid convex pieces catch it, as does the shapely verifier."""
    big = Building(shapely.box(-100, -100, 100, 100), 80.0, "big")
    path = _path((-20, 0, 30), (20, 0, 30))
    corners = np.array([(x, y, z) for x in (-100, 100) for y in (-100, 100) for z in (0, 80)])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    mesh = fcl.BVHModel()
    mesh.beginModel(len(corners), len(faces))
    mesh.addSubModel(corners.astype(float), np.array(faces))
    mesh.endModel()
    (capsule,) = swept_capsules(path, R)
    assert fcl.collide(fcl.CollisionObject(mesh), capsule) == 0
    prisms = PrismSet([big])
    assert fcl_check(path, prisms, R).obstacle_id == "big"
    assert verify_path(path, prisms, vertical_ends=False).min_clearance_m == 0.0


@pytest.mark.parametrize(
    ("path", "clear"),
    [
        (_path((-46, 0, 20), (-20, 0, 20)), False),  # 4 m from the unlimited cylinder
        (_path((-44, 0, 20), (-20, 0, 20)), True),  # 6 m
        (_path((290, 0, 24), (330, 0, 24)), True),  # 6 m under the slab's floor
        (_path((290, 0, 26), (330, 0, 26)), False),
        (_path((290, 0, 66), (330, 0, 66)), True),  # 6 m over its ceiling
        (_path((310, 0, 0), (310, 0, 100)), False),  # climbing through it
    ],
)
def test_keep_out_volumes_are_kept_out_of_by_r(path: np.ndarray, clear: bool) -> None:
    volumes = [
        KeepOutVolume(shapely.Point(-100, 0).buffer(50), 0.0, math.inf, "nfz"),
        KeepOutVolume(shapely.box(300, -10, 320, 10), 30.0, 60.0, "slab"),
    ]
    prisms = PrismSet([BLOCK])
    report = fcl_check(path, prisms, R, volumes)
    assert report.clear is clear
    assert report.clear or report.is_volume
    assert (_shapely_clear(path, prisms, volumes) >= R) is clear
    words = fcl_violations(path, prisms, R, volumes)
    assert bool(words) is not clear


@st.composite
def cities(draw: st.DrawFn) -> tuple[list[Building], list[KeepOutVolume], np.ndarray]:
    """A few buildings (boxes and rotated L-shapes, some raised), a few volumes (cylinders
    and boxes, with floors and maybe unlimited ceilings) and a polyline among them."""
    buildings = []
    for k in range(draw(st.integers(1, 4))):
        w, d = draw(st.floats(4, 30)), draw(st.floats(4, 30))
        footprint = shapely.box(0, 0, w, d)
        if draw(st.booleans()):
            footprint = footprint.union(shapely.box(0, 0, w / 3, d * 2))
        footprint = affinity.rotate(footprint, draw(st.floats(0, 180)), origin=(0, 0))
        footprint = affinity.translate(
            footprint, draw(st.floats(-50, 50)), draw(st.floats(-50, 50))
        )
        height = draw(st.floats(8, 60))
        floor = draw(st.sampled_from([0.0, 0.0, height * 0.4]))
        buildings.append(Building(footprint, height, f"b{k}", min_height_m=floor))
    volumes = []
    for k in range(draw(st.integers(0, 2))):
        x, y = draw(st.floats(-60, 60)), draw(st.floats(-60, 60))
        if draw(st.booleans()):
            footprint = shapely.Point(x, y).buffer(draw(st.floats(5, 30)))
        else:
            footprint = shapely.box(x, y, x + draw(st.floats(5, 40)), y + draw(st.floats(5, 40)))
        floor = draw(st.sampled_from([0.0, 20.0, 40.0]))
        ceiling = draw(st.sampled_from([math.inf, floor + 15.0]))
        volumes.append(KeepOutVolume(footprint, floor, ceiling, f"v{k}"))
    vertices = draw(
        st.lists(
            st.tuples(st.floats(-80, 80), st.floats(-80, 80), st.floats(0, 80)),
            min_size=2,
            max_size=5,
        )
    )
    return buildings, volumes, np.array(vertices, float)


@settings(max_examples=150, deadline=None)
@given(city=cities())
def test_both_checks_agree_on_random_cities(
    city: tuple[list[Building], list[KeepOutVolume], np.ndarray],
) -> None:
    """Away from the boundary (within 5 cm of r, the shapely bound's slack) the engines give
    the same answer."""
    buildings, volumes, path = city
    prisms = PrismSet(buildings)
    shapely_clearance = _shapely_clear(path, prisms, volumes)
    clear = fcl_check(path, prisms, R, volumes).clear
    if shapely_clearance >= R + 0.05:
        assert clear
    elif shapely_clearance < R - 0.05:
        assert not clear


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 50)), min_size=2, max_size=8
    ),
    st.integers(1, 20),
)
def test_straight_runs_keep_the_polyline(
    vertices: list[tuple[float, float, float]], n: int
) -> None:
    """Samples dropped from straight runs lie on the kept polyline (to the tolerance), and
    the ends are kept."""
    corners = np.array(vertices, float)
    points = np.vstack(
        [a + np.linspace(0, 1, n + 1)[:-1, None] * (b - a) for a, b in itertools.pairwise(corners)]
        + [corners[-1:]]
    )
    kept = _straight_runs(points)
    assert np.array_equal(kept[0], points[0]) and np.array_equal(kept[-1], points[-1])
    kept_line = shapely.LineString(kept) if len(kept) > 1 else shapely.Point(kept[0])
    # shapely measures in 2D; check the offset in 3D against each kept segment.
    for p in points:
        offsets = [
            np.linalg.norm(
                p
                - (a + np.clip((p - a) @ (b - a) / max((b - a) @ (b - a), 1e-300), 0, 1) * (b - a))
            )
            for a, b in itertools.pairwise(kept)
        ] or [float(np.linalg.norm(p - kept[0]))]
        assert min(offsets) <= MERGE_TOLERANCE_M + 1e-9
    assert kept_line.length <= shapely.LineString(points).length + 1e-6 if len(kept) > 1 else True


def test_the_scene_is_built_once_and_shared_by_threads() -> None:
    """Threads share one scene; each gets the answer a single thread gets."""
    prisms = PrismSet([BLOCK, L_SHAPE, BRIDGE])
    assert fcl_scene_for(prisms) is fcl_scene_for(prisms)
    rng = np.random.default_rng(3)
    paths = [rng.uniform([-30, -30, 0], [130, 60, 40], size=(4, 3)) for _ in range(40)]
    alone = [fcl_check(p, prisms, R) for p in paths]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda p: fcl_check(p, prisms, R), paths * 3))
    assert together == alone * 3
    assert any(r.clear for r in alone) and any(not r.clear for r in alone)


CITY = [
    Building(shapely.box(40, -20, 60, 20), 40.0, "middle"),
    Building(shapely.box(100, 30, 130, 60), 25.0, "north"),
]


def test_a_planned_leg_passes_both_checks() -> None:
    index = ObstacleIndex(CITY)
    params = PlanningParams(time_budget_s=10.0)
    result = plan_leg((0, 0, 0), (160, 0, 0), index, Vehicle(), params)
    assert isinstance(result, LegResult)
    assert fcl_check(result.samples, index.prisms, R).clear
    assert result.report.min_clearance_m >= R


def test_a_path_failing_only_the_fcl_check_is_never_returned(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The FCL check is wired where the shapely one is: a failure raises UnsafePathError."""
    monkeypatch.setattr(
        flyable,
        "fcl_violations",
        lambda *_args, **_kwargs: ["the FCL check finds the path too close"],
    )
    index = ObstacleIndex(CITY)
    with pytest.raises(UnsafePathError, match="FCL check"):
        plan_leg((0, 0, 0), (160, 0, 0), index, Vehicle(), PlanningParams(time_budget_s=10.0))


def test_a_volume_the_planner_was_not_told_to_avoid_fails_verification() -> None:
    """Volumes given for verification but not as keep-outs (a planner bug): the straight leg
    through a no-fly cylinder is refused by both checks, never returned."""
    index = ObstacleIndex([])
    volume = KeepOutVolume(shapely.Point(80, 0).buffer(15), 0.0, math.inf, "stadium")
    with pytest.raises(UnsafePathError, match="stadium"):
        plan_leg(
            (0, 0, 0),
            (160, 0, 0),
            index,
            Vehicle(),
            PlanningParams(time_budget_s=10.0),
            volumes=[volume],
        )


def test_the_fcl_check_goes_window_by_window_and_stops_at_the_deadline() -> None:
    """A long path is checked in windows sharing their end samples: a contact in any window
    is found, and an expired deadline stops the check (issue 10: bounded work)."""
    from core.model import PlanningTimeoutError
    from core.verify_fcl import WINDOW_SAMPLES

    prisms = PrismSet(CITY)
    count = 3 * WINDOW_SAMPLES
    far = np.column_stack(
        [np.linspace(-400, -300, count), np.full(count, -200.0), np.full(count, 5.0)]
    )
    assert fcl_violations(far, prisms, R) == []
    through = far.copy()
    through[-2:] = [[45.0, 0.0, 5.0], [50.0, 0.0, 5.0]]  # into "middle"
    assert fcl_violations(through, prisms, R) and not fcl_check(through, prisms, R).clear
    with pytest.raises(PlanningTimeoutError):
        fcl_violations(far, prisms, R, deadline=0.0)
