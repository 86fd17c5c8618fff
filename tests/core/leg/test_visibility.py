"""The visibility-graph fallback: a named scene whose answer is known, and the lazy graph search
against brute force (Dijkstra on the complete graph) on random scenes."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry import Point

from core import AirspaceChecker, Building, Margins, ObstacleIndex
from core.leg.visibility import _corridor, shortest_level_path
from tests.support.scenes import Scene, scene, scenes

HARD, GROW, TOP = 0.75, 3.75, 1.75


def _nodes(
    checker: AirspaceChecker,
    start: tuple[float, float],
    goal: tuple[float, float],
    altitude_m: float,
    clearance_m: float,
) -> list[tuple[float, float]]:
    """The nodes of the leg's graph (start, goal, corners)."""
    xy = _corridor(checker, start, goal, altitude_m, clearance_m).xy
    return [(float(x), float(y)) for x, y in xy]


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


def _brute_force_length(
    checker: AirspaceChecker, nodes: list[tuple[float, float]], altitude_m: float
) -> float:
    """Dijkstra on the complete visibility graph: every pair of nodes checked."""
    count = len(nodes)
    weights = np.zeros((count, count))
    for i, j in itertools.combinations(range(count), 2):
        if checker.segment_clear((*nodes[i], altitude_m), (*nodes[j], altitude_m)):
            weights[i, j] = weights[j, i] = max(math.dist(nodes[i], nodes[j]), 1e-12)
    return float(dijkstra(csr_matrix(weights), indices=0)[1])


def _path_length(path: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in itertools.pairwise(path))


def _leg_checker(scene: Scene) -> AirspaceChecker:
    layer = scene.index.layer(5.0)
    return AirspaceChecker.for_leg(layer, Margins(GROW, HARD, TOP), 120.0, scene.start, scene.goal)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(scenes(min_buildings=4, max_buildings=16, tall_share=0.8), st.sampled_from([70.0, 100.0]))
def test_the_lazy_search_equals_the_complete_graph(scene: Scene, altitude_m: float) -> None:
    """Against brute force (Dijkstra on the complete graph, every pair of nodes checked): a
    path the lazy search returns runs from start to goal on clear edges and is as short as
    the complete graph's shortest (string pulling cannot shorten a shortest path)."""
    checker = _leg_checker(scene)
    start, goal = scene.start[:2], scene.goal[:2]
    best = _brute_force_length(checker, _nodes(checker, start, goal, altitude_m, 0.5), altitude_m)
    path = shortest_level_path(checker, start, goal, altitude_m, 0.5, math.inf)
    if path is None:
        return
    assert path[0] == start and path[-1] == goal
    assert all(
        checker.segment_clear((*a, altitude_m), (*b, altitude_m))
        for a, b in itertools.pairwise(path)
    )
    assert math.isclose(_path_length(path), best, rel_tol=1e-9)


@pytest.mark.parametrize(("seed", "count"), [(74, 4), (55, 5)], ids=["enclosed", "longer"])
def test_the_lazy_search_finds_the_shortest_path_of_the_complete_graph(
    seed: int, count: int
) -> None:
    """The scenes where the former lazy A* (a blocked node tried only a few predecessors) gave
    up on an open start, or closed a node on a longer way: Dijkstra with lazily checked edges
    finds the brute-force optimum."""
    scene_ = scene(seed, count, tall_share=0.8)
    assert scene_ is not None
    checker = _leg_checker(scene_)
    start, goal = scene_.start[:2], scene_.goal[:2]
    best = _brute_force_length(checker, _nodes(checker, start, goal, 70.0, 0.5), 70.0)
    assert math.isfinite(best)
    path = shortest_level_path(checker, start, goal, 70.0, 0.5, math.inf)
    assert path is not None
    assert _path_length(path) == pytest.approx(best, rel=1e-9)
