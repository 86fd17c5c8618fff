"""The batched checks (`segments_clear`, `points_clear`) against the one-at-a-time rule they
vectorise: on random scenes, segments (level, sloped, through margins, from the leg's ends,
degenerate) and points, with and without exemptions, they answer exactly as `segment_clear`
and `point_clear` do."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core import AirspaceChecker, Margins
from tests.support.scenes import Scene, scenes

MARGINS = (Margins(3.75, 0.75, 1.75), Margins(0.75, 0.75, 1.75), Margins(16.75, 0.75, 1.75))


def _segments(scene: Scene, seed: int, count: int) -> np.ndarray:
    """Random segments over the scene, some from its start and goal, some level, a few of no
    length (rows x0, y0, z0, x1, y1, z1)."""
    rng = np.random.default_rng(seed)
    xy0, xy1 = rng.uniform(-320, 320, (count, 2)), rng.uniform(-320, 320, (count, 2))
    ends = np.column_stack([xy0, rng.uniform(0, 170, count), xy1, rng.uniform(0, 170, count)])
    ends[::5, :3] = scene.start
    ends[1::5, 3:] = scene.goal
    ends[2::4, 5] = ends[2::4, 2]  # level
    ends[3::9, 3:] = ends[3::9, :3]  # no length
    return ends


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    scenes(min_buildings=1, max_buildings=12),
    st.integers(0, 2**31 - 1),
    st.sampled_from(MARGINS),
    st.booleans(),
)
def test_segments_clear_answers_as_segment_clear(
    scene: Scene, seed: int, margins: Margins, exempting: bool
) -> None:
    layer = scene.index.layer(5.0)
    checker = (
        AirspaceChecker.for_leg(layer, margins, 150.0, scene.start, scene.goal)
        if exempting
        else AirspaceChecker(layer, margins, 150.0)
    )
    ends = _segments(scene, seed, 60)
    expected = [checker.segment_clear(row[:3], row[3:]) for row in ends]
    assert checker.segments_clear(ends).tolist() == expected


@settings(max_examples=40, deadline=None, derandomize=True)
@given(scenes(min_buildings=1, max_buildings=12), st.integers(0, 2**31 - 1))
def test_points_clear_answers_as_point_clear(scene: Scene, seed: int) -> None:
    rng = np.random.default_rng(seed)
    checker = AirspaceChecker(scene.index.layer(5.0), MARGINS[0], 150.0)
    # Near the buildings' walls and tops as well as anywhere.
    centres = np.array([b.footprint.centroid.coords[0] for b in scene.buildings])
    near = centres[rng.integers(0, len(centres), 80)] + rng.normal(0, 30, (80, 2))
    xy = np.vstack([near, rng.uniform(-320, 320, (40, 2))])
    points = np.column_stack([xy, rng.uniform(0, 170, len(xy))])
    expected = [checker.point_clear(p) for p in points]
    assert checker.points_clear(points).tolist() == expected
