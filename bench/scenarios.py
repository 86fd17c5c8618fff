"""Seeded random cities: the seed paper's five environments (Fig. 8) and its Table 3 instances.

The paper shows its environments only as pictures, so their geometry here is a reading of
them, kept simple and documented:
- "corridors": rectangular blocks on a grid of cells, long along x, with wide streets between
  the rows (the corridors) and narrower gaps between neighbours in a row;
- "cylinders": circular footprints (polygonised circles) of varied radii at random places;
- "cylinders with corridors": circles on the same grid of cells.
Sparse and dense differ in how many grid cells are left empty and in the obstacles' sizes.
Obstacles never overlap (gaps of at least `MIN_GAP_M`), stay inside the map and keep
`KEEP_CLEAR_M` from the start and goal, which are on the ground at opposite corners. Heights are
uniform in 30-100 m (Section 5.1.1). The same seed always gives the same scenario.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace

import numpy as np
import shapely

from core.model import Building


class Environment(enum.StrEnum):
    """The five obstacle layouts of the paper's Fig. 8, (a) to (e)."""

    SPARSE_CORRIDORS = "sparse_corridors"
    SPARSE_CYLINDERS = "sparse_cylinders"
    DENSE_CORRIDORS = "dense_corridors"
    DENSE_CYLINDERS = "dense_cylinders"
    DENSE_CYLINDERS_CORRIDORS = "dense_cylinders_corridors"


HEIGHT_RANGE_M = (30.0, 100.0)
"""Obstacle heights, uniform (the paper's Section 5.1.1)."""

CORNER_OFFSET_M = 20.0
"""Start and goal are this far from the map's corners along x and y."""

KEEP_CLEAR_M = 40.0
"""No footprint comes closer than this to the start or the goal."""

MIN_GAP_M = 10.0
"""No two footprints come closer than this."""

_STREET_M = 40.0
"""Width of the corridors between rows of grid cells."""

_ROW_GAP_M = 15.0
"""Gap between neighbouring cells within a row."""

_MAX_BLOCK_M = (250.0, 120.0)
"""Largest block (along x, along y) on a grid: big maps get more space, not bigger blocks."""

_MAX_GRID_RADIUS_M = 60.0
"""Largest cylinder on a grid."""

_CIRCLE_SEGMENTS = 8
"""Segments per quarter circle of a polygonised cylinder (a 32-gon)."""

_PLACEMENT_ATTEMPTS = 20_000


@dataclass(frozen=True)
class _Layout:
    """How one environment fills its map: share of grid cells used and footprint sizes
    (fractions of a cell's usable area for grids, metres for free cylinders)."""

    grid: bool
    occupancy: float = 0.0
    width_fraction: tuple[float, float] = (0.0, 0.0)
    depth_fraction: tuple[float, float] = (0.0, 0.0)
    radius_m: tuple[float, float] = (0.0, 0.0)
    circles: bool = False


_LAYOUTS = {
    Environment.SPARSE_CORRIDORS: _Layout(
        grid=True, occupancy=0.5, width_fraction=(0.4, 0.9), depth_fraction=(0.2, 0.5)
    ),
    Environment.SPARSE_CYLINDERS: _Layout(grid=False, radius_m=(20.0, 60.0), circles=True),
    Environment.DENSE_CORRIDORS: _Layout(
        grid=True, occupancy=0.85, width_fraction=(0.6, 1.0), depth_fraction=(0.3, 0.8)
    ),
    Environment.DENSE_CYLINDERS: _Layout(grid=False, radius_m=(10.0, 40.0), circles=True),
    Environment.DENSE_CYLINDERS_CORRIDORS: _Layout(
        grid=True, occupancy=0.85, width_fraction=(0.5, 1.0), circles=True
    ),
}

_A, _B, _C, _D, _E = Environment  # Fig. 8 (a)-(e)
TABLE3: dict[str, tuple[Environment, int, float]] = {
    "E1": (_A, 8, 1000.0),
    "E2": (_B, 8, 1000.0),
    "E3": (_C, 20, 1000.0),
    "E4": (_D, 40, 1000.0),
    "E5": (_E, 30, 1000.0),
    "E6": (_A, 8, 2000.0),
    "E7": (_B, 8, 2000.0),
    "E8": (_C, 20, 2000.0),
    "E9": (_D, 40, 2000.0),
    "E10": (_E, 30, 2000.0),
    "E11": (_A, 32, 2000.0),
    "E12": (_B, 32, 2000.0),
    "E13": (_C, 80, 2000.0),
    "E14": (_D, 160, 2000.0),
    "E15": (_E, 120, 2000.0),
}
"""Table 3 of the paper: instance name -> (environment, number of obstacles, map side in m)."""


@dataclass(frozen=True)
class Scenario:
    """A square map of side `size_m` with its buildings, a start and a goal on the ground."""

    name: str
    environment: Environment
    size_m: float
    buildings: tuple[Building, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]


def table3_instance(name: str, seed: int) -> Scenario:
    """Instance `name` ("E1".."E15") of the paper's Table 3, drawn with `seed`."""
    if name not in TABLE3:
        raise ValueError(f"unknown Table 3 instance {name!r}; expected one of E1..E15")
    environment, count, size = TABLE3[name]
    return replace(generate_environment(environment, count, size, seed), name=name)


def generate_environment(
    environment: Environment | str, n_obstacles: int, size_m: float, seed: int
) -> Scenario:
    """A random scenario of `environment` with `n_obstacles` buildings on a `size_m` square.

    Raises ValueError when that many obstacles do not fit with the required gaps.
    """
    kind = Environment(environment)
    if n_obstacles < 0:
        raise ValueError("n_obstacles must be >= 0")
    if not (math.isfinite(size_m) and size_m > 4 * KEEP_CLEAR_M):
        raise ValueError(f"size_m must be finite and > {4 * KEEP_CLEAR_M} m")
    rng = np.random.default_rng(seed)
    start = (CORNER_OFFSET_M, CORNER_OFFSET_M, 0.0)
    goal = (size_m - CORNER_OFFSET_M, size_m - CORNER_OFFSET_M, 0.0)
    ends = shapely.multipoints([start[:2], goal[:2]])
    layout = _LAYOUTS[kind]
    if layout.grid:
        footprints = _grid_footprints(rng, layout, n_obstacles, size_m, ends)
    else:
        footprints = _free_cylinders(rng, layout, n_obstacles, size_m, ends)
    heights = rng.uniform(*HEIGHT_RANGE_M, size=len(footprints))
    buildings = tuple(
        Building(footprint=footprint, height_m=float(height), id=f"b{index:03d}")
        for index, (footprint, height) in enumerate(zip(footprints, heights, strict=True))
    )
    return Scenario(
        name=f"{kind.value}-n{n_obstacles}-{size_m:g}m-seed{seed}",
        environment=kind,
        size_m=float(size_m),
        buildings=buildings,
        start=start,
        goal=goal,
    )


def _grid_footprints(
    rng: np.random.Generator,
    layout: _Layout,
    count: int,
    size_m: float,
    ends: shapely.Geometry,
) -> list[shapely.Polygon]:
    """One footprint in each of `count` random grid cells. A cell's usable area leaves half a
    street above and below (the corridors) and half a row gap left and right, so footprints in
    different cells are at least `_ROW_GAP_M` apart."""
    cells = max(math.ceil(count / layout.occupancy), count + 2)  # corners may be refused
    columns = math.ceil(math.sqrt(cells))
    rows = math.ceil(cells / columns)
    width, depth = size_m / columns, size_m / rows
    usable_w, usable_d = width - _ROW_GAP_M, depth - _STREET_M
    if usable_w <= 0 or usable_d <= 0:
        raise ValueError(f"{count} obstacles do not fit on a {size_m:g} m map with corridors")
    footprints: list[shapely.Polygon] = []
    for cell in rng.permutation(rows * columns):
        if len(footprints) == count:
            break
        x0 = (cell % columns) * width + _ROW_GAP_M / 2
        y0 = (cell // columns) * depth + _STREET_M / 2
        if layout.circles:
            largest = min(usable_w, usable_d, 2 * _MAX_GRID_RADIUS_M)
            radius = 0.5 * largest * rng.uniform(*layout.width_fraction)
            cx = x0 + rng.uniform(radius, usable_w - radius)
            cy = y0 + rng.uniform(radius, usable_d - radius)
            footprint = _circle(cx, cy, radius)
        else:
            w = min(usable_w, _MAX_BLOCK_M[0]) * rng.uniform(*layout.width_fraction)
            d = min(usable_d, _MAX_BLOCK_M[1]) * rng.uniform(*layout.depth_fraction)
            x = x0 + rng.uniform(0.0, usable_w - w)
            y = y0 + rng.uniform(0.0, usable_d - d)
            footprint = shapely.box(x, y, x + w, y + d)
        if shapely.distance(footprint, ends) >= KEEP_CLEAR_M:
            footprints.append(footprint)
    if len(footprints) < count:
        raise ValueError(f"{count} obstacles do not fit on a {size_m:g} m map with corridors")
    return footprints


def _free_cylinders(
    rng: np.random.Generator,
    layout: _Layout,
    count: int,
    size_m: float,
    ends: shapely.Geometry,
) -> list[shapely.Polygon]:
    """`count` circles at random places by rejection sampling, `MIN_GAP_M` apart (measured on
    the true circles, which contain their polygons)."""
    centers = np.empty((0, 2))
    radii = np.empty(0)
    for _ in range(_PLACEMENT_ATTEMPTS):
        if len(radii) == count:
            break
        radius = rng.uniform(*layout.radius_m)
        center = rng.uniform(radius, size_m - radius, size=2)
        gaps = np.hypot(*(centers - center).T) - radii - radius
        if (gaps < MIN_GAP_M).any():
            continue
        if shapely.distance(shapely.Point(center), ends) - radius < KEEP_CLEAR_M:
            continue
        centers = np.vstack((centers, center))
        radii = np.append(radii, radius)
    if len(radii) < count:
        raise ValueError(f"{count} cylinders do not fit on a {size_m:g} m map")
    return [_circle(x, y, r) for (x, y), r in zip(centers, radii, strict=True)]


def _circle(x: float, y: float, radius: float) -> shapely.Polygon:
    return shapely.Point(x, y).buffer(radius, quad_segs=_CIRCLE_SEGMENTS)
