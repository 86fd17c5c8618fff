"""Small random scenes for the property tests of the leg planner's parts: a few buildings
(cylinders, boxes, L-shaped blocks, rotated) in a 600 m square, a start and a goal on the
ground at opposite sides, both usable as stops."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import Point, box

from core import Building, ObstacleIndex, check_stop

SAFETY_M = 5.0


@dataclass(frozen=True)
class Scene:
    buildings: tuple[Building, ...]
    index: ObstacleIndex
    start: tuple[float, float, float]
    goal: tuple[float, float, float]


def _building(rng: np.random.Generator, name: str, tall_share: float) -> Building:
    cx, cy = rng.uniform(-220, 220, 2)
    kind = rng.random()
    if kind < 0.35:
        shape = Point(cx, cy).buffer(rng.uniform(5, 40))
    elif kind < 0.55:
        w, h = rng.uniform(8, 25), rng.uniform(50, 180)
        shape = box(cx, cy, cx + w, cy + h).union(box(cx, cy, cx + h, cy + w))
    else:
        shape = box(cx, cy, cx + rng.uniform(10, 90), cy + rng.uniform(10, 90))
    shape = affinity.rotate(shape, rng.uniform(0, 180), origin="centroid")
    height = rng.uniform(100, 160) if rng.random() < tall_share else rng.uniform(20, 90)
    return Building(shape, float(height), name)


def scene(seed: int, count: int, tall_share: float = 0.5) -> Scene | None:
    """The scene of `count` buildings drawn from `seed`; None when no usable start or goal
    was found."""
    rng = np.random.default_rng(seed)
    buildings = tuple(_building(rng, f"b{i}", tall_share) for i in range(count))
    index = ObstacleIndex(buildings)
    ends = []
    for x in (-300.0, 300.0):
        for _ in range(50):
            point = (x, float(rng.uniform(-250, 250)), 0.0)
            if check_stop(index, point, SAFETY_M).usable:
                ends.append(point)
                break
    if len(ends) < 2:
        return None
    return Scene(buildings, index, ends[0], ends[1])


@st.composite
def scenes(
    draw: st.DrawFn, min_buildings: int = 1, max_buildings: int = 8, tall_share: float = 0.5
) -> Scene:
    """A scene whose start and goal are usable stops at the default safety distance; a share
    `tall_share` of its buildings stand above 100 m (the rest between 20 and 90 m)."""
    seed = draw(st.integers(0, 2**31 - 1))
    found = scene(seed, draw(st.integers(min_buildings, max_buildings)), tall_share)
    assume(found is not None)
    assert found is not None
    return found
