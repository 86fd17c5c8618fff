"""Scenario generator: Table 3 counts and sizes, determinism, and the layout's guarantees."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import shapely

from bench.scenarios import (
    HEIGHT_RANGE_M,
    MIN_GAP_M,
    TABLE3,
    Environment,
    Scenario,
    generate_environment,
    table3_instance,
)

PAPER_TABLE3 = {
    "E1": ("sparse_corridors", 8, 1000.0),
    "E2": ("sparse_cylinders", 8, 1000.0),
    "E3": ("dense_corridors", 20, 1000.0),
    "E4": ("dense_cylinders", 40, 1000.0),
    "E5": ("dense_cylinders_corridors", 30, 1000.0),
    "E6": ("sparse_corridors", 8, 2000.0),
    "E7": ("sparse_cylinders", 8, 2000.0),
    "E8": ("dense_corridors", 20, 2000.0),
    "E9": ("dense_cylinders", 40, 2000.0),
    "E10": ("dense_cylinders_corridors", 30, 2000.0),
    "E11": ("sparse_corridors", 32, 2000.0),
    "E12": ("sparse_cylinders", 32, 2000.0),
    "E13": ("dense_corridors", 80, 2000.0),
    "E14": ("dense_cylinders", 160, 2000.0),
    "E15": ("dense_cylinders_corridors", 120, 2000.0),
}


def test_table3_matches_the_paper() -> None:
    assert {name: (env.value, n, size) for name, (env, n, size) in TABLE3.items()} == PAPER_TABLE3


@pytest.mark.parametrize("name", list(PAPER_TABLE3))
@pytest.mark.parametrize("seed", [0, 7])
def test_table3_instance_guarantees(name: str, seed: int) -> None:
    scenario = table3_instance(name, seed)
    environment, count, size = PAPER_TABLE3[name]
    assert scenario.name == name
    assert scenario.environment == Environment(environment)
    assert scenario.size_m == size
    assert len(scenario.buildings) == count
    assert len({b.id for b in scenario.buildings}) == count
    _check_layout(scenario)


def _check_layout(scenario: Scenario) -> None:
    size = scenario.size_m
    footprints = [b.footprint for b in scenario.buildings]
    for building in scenario.buildings:
        assert HEIGHT_RANGE_M[0] <= building.height_m <= HEIGHT_RANGE_M[1]
        xmin, ymin, xmax, ymax = building.footprint.bounds
        assert min(xmin, ymin) >= 0 and max(xmax, ymax) <= size
    for a, b in itertools.combinations(footprints, 2):
        assert shapely.distance(a, b) >= MIN_GAP_M - 1e-9
    for end in (scenario.start, scenario.goal):
        assert end[2] == 0.0
        point = shapely.Point(end[:2])
        assert all(shapely.distance(point, f) >= 30.0 for f in footprints)
    # Opposite corners of the map.
    assert scenario.start[0] < 0.1 * size and scenario.start[1] < 0.1 * size
    assert scenario.goal[0] > 0.9 * size and scenario.goal[1] > 0.9 * size


def test_same_seed_same_scenario_and_different_seed_differs() -> None:
    for environment in Environment:
        a = generate_environment(environment, 20, 1000.0, seed=3)
        b = generate_environment(environment.value, 20, 1000.0, seed=3)
        c = generate_environment(environment, 20, 1000.0, seed=4)
        assert [(x.id, x.height_m, x.footprint.wkb) for x in a.buildings] == [
            (x.id, x.height_m, x.footprint.wkb) for x in b.buildings
        ]
        assert a == b  # the dataclasses compare equal field by field
        assert [x.footprint.wkb for x in a.buildings] != [x.footprint.wkb for x in c.buildings]


def test_shapes_follow_the_environment() -> None:
    blocks = generate_environment("dense_corridors", 30, 1000.0, seed=1)
    assert all(len(shapely.get_coordinates(b.footprint)) == 5 for b in blocks.buildings)
    for environment in ("sparse_cylinders", "dense_cylinders", "dense_cylinders_corridors"):
        scenario = generate_environment(environment, 30, 1000.0, seed=1)
        radii = []
        for building in scenario.buildings:
            coords = shapely.get_coordinates(building.footprint)[:-1]
            distances = np.hypot(*(coords - coords.mean(axis=0)).T)
            assert len(coords) >= 16
            assert np.ptp(distances) < 1e-6 * distances.mean()  # a polygonised circle
            radii.append(distances.mean())
        assert np.ptp(radii) > 5.0  # varied radii


def test_corridor_layout_leaves_streets() -> None:
    """Between the rows of a corridor layout there is a street no footprint crosses."""
    scenario = generate_environment("dense_corridors", 80, 2000.0, seed=2)
    union = shapely.union_all([b.footprint for b in scenario.buildings])
    ys = np.arange(0.0, 2000.0, 1.0)
    lines = shapely.linestrings([[(0.0, y), (2000.0, y)] for y in ys])
    free = ~shapely.intersects(lines, union)
    assert free.sum() >= 10 * 20  # at least ten streets about 20 m wide or more


@pytest.mark.parametrize(
    ("environment", "count", "size"),
    [("dense_cylinders", 5000, 1000.0), ("dense_corridors", 5000, 1000.0)],
)
def test_too_many_obstacles_is_an_error(environment: str, count: int, size: float) -> None:
    with pytest.raises(ValueError, match="fit"):
        generate_environment(environment, count, size, seed=0)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError):
        table3_instance("E16", 0)
    with pytest.raises(ValueError):
        generate_environment("forest", 3, 1000.0, seed=0)
    with pytest.raises(ValueError):
        generate_environment("dense_corridors", 3, 100.0, seed=0)
