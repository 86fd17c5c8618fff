"""The visibility-graph fallback: named scenes whose answer is known."""

from __future__ import annotations

import itertools
import math

from shapely.geometry import Point

from core.airspace.checker import AirspaceChecker, Margins
from core.airspace.obstacles import ObstacleIndex
from core.leg.visibility import shortest_level_path
from core.model import Building

HARD, GROW, TOP = 0.75, 3.75, 1.75


def _tower(x: float, y: float, name: str) -> Building:
    return Building(Point(x, y).buffer(10.0, quad_segs=32), 100.0, name)


def test_an_edge_leaving_one_margin_keeps_the_margin_of_the_next() -> None:
    """The start lies in tower a's margin (outside its hard margin) and the straight line to
    the goal runs through tower b's margin. Leaving a's margin is allowed; entering b's is
    not. The visibility graph used to forgive every envelope once the first one it met held
    an end of the edge, and flew straight through b's margin."""
    radius = ObstacleIndex([_tower(0, 0, "a")]).layer(5.0).a[0]
    b_y = 17.0 + radius + 0.5 * (HARD + GROW)  # the line y = 17 is in b's margin, not its hard one
    layer = ObstacleIndex([_tower(0, 0, "a"), _tower(100, b_y, "b")]).layer(5.0)
    assert radius + HARD < 17.0 < radius + GROW
    checker = AirspaceChecker(layer, Margins(GROW, HARD, TOP), 90.0)
    path = shortest_level_path(checker, (0.0, 17.0), (200.0, 17.0), 60.0, 0.5, math.inf)
    assert path is not None and len(path) > 2
    assert all(checker.segment_clear((*a, 60.0), (*b, 60.0)) for a, b in itertools.pairwise(path))
    assert all(y < 17.0 for _, y in path[1:-1])  # round b on the side away from it
