"""The city's level graph and the compiled graph search: cached answers equal uncached ones,
every cached edge is clear by the checker's rule, scipy's Dijkstra equals a plain one, and
the dense graph's paths are clear from start to goal."""

from __future__ import annotations

import gc
import heapq
import itertools
import math
import weakref
from unittest import mock

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core import AirspaceChecker, Margins
from core.airspace.obstacles import EnvelopeLayer
from core.leg import visibility
from core.leg.level_graph import LevelGraph, level_graph
from core.leg.visibility import _route, shortest_level_path
from tests.support.scenes import Scene, scene, scenes

MARGINS = Margins(3.75, 0.75, 1.75)


def _plain_dijkstra(count: int, edges: list[tuple[int, int, float]]) -> float:
    """Distance from node 0 to node 1 on the undirected graph, with a heap."""
    adjacent: dict[int, list[tuple[int, float]]] = {}
    for u, v, w in edges:
        adjacent.setdefault(u, []).append((v, w))
        adjacent.setdefault(v, []).append((u, w))
    best = [math.inf] * count
    best[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > best[u]:
            continue
        for v, w in adjacent.get(u, []):
            if d + w < best[v]:
                best[v] = d + w
                heapq.heappush(heap, (d + w, v))
    return best[1]


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(2, 12), st.data())
def test_the_compiled_search_equals_a_plain_dijkstra(count: int, data: st.DataObject) -> None:
    pairs = list(itertools.combinations(range(count), 2))
    chosen = data.draw(st.lists(st.sampled_from(pairs), unique=True, max_size=len(pairs)))
    weights = data.draw(st.lists(st.floats(0.1, 100.0), min_size=len(chosen), max_size=len(chosen)))
    edges = [(u, v, w) for (u, v), w in zip(chosen, weights, strict=True)]
    rows = np.array([u for u, _, _ in edges], dtype=np.int64)
    cols = np.array([v for _, v, _ in edges], dtype=np.int64)
    path = _route(count, rows, cols, np.array(weights, dtype=float))
    expected = _plain_dijkstra(count, edges)
    if path is None:
        assert math.isinf(expected)
        return
    weight = {frozenset((u, v)): w for u, v, w in edges}
    assert path[0] == 0 and path[-1] == 1
    length = sum(weight[frozenset(step)] for step in itertools.pairwise(path))
    assert math.isclose(length, expected, rel_tol=1e-9)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(
    scenes(min_buildings=4, max_buildings=16, tall_share=0.8),
    st.sampled_from([70.0, 120.0]),
    st.integers(0, 2**31 - 1),
)
def test_cached_edges_equal_uncached_ones_and_are_clear(
    scene: Scene, altitude_m: float, seed: int
) -> None:
    """Edges filled a few nodes at a time, in any order, are the edges filled all at once;
    each is clear by the checker's own rule (with nothing exempt)."""
    layer = scene.index.layer(5.0)
    piecemeal = LevelGraph(layer, MARGINS, altitude_m, 0.5)
    at_once = LevelGraph(layer, MARGINS, altitude_m, 0.5)
    everyone = np.arange(len(at_once))
    rng = np.random.default_rng(seed)
    for chunk in np.array_split(rng.permutation(everyone), 4):
        piecemeal.edges_among(layer, np.sort(chunk))
    assert np.array_equal(piecemeal.xy, at_once.xy)
    first = piecemeal.edges_among(layer, everyone)
    second = at_once.edges_among(layer, everyone)
    assert set(zip(*map(np.ndarray.tolist, first), strict=True)) == set(
        zip(*map(np.ndarray.tolist, second), strict=True)
    )
    checker = AirspaceChecker(layer, MARGINS, math.inf)
    z = altitude_m
    for u, v in zip(*map(np.ndarray.tolist, second), strict=True):
        assert checker.segment_clear((*at_once.xy[u], z), (*at_once.xy[v], z))


def test_a_graph_is_made_once_per_layer_margins_and_altitude_and_goes_with_its_layer() -> None:
    found = scene(3, 8)
    assert found is not None
    layer = EnvelopeLayer(found.buildings, 5.0)
    graph = level_graph(layer, MARGINS, 70.0, 0.5)
    assert level_graph(layer, MARGINS, 70.0, 0.5) is graph
    assert level_graph(layer, MARGINS, 80.0, 0.5) is not graph
    gone = weakref.ref(layer)
    del layer
    gc.collect()
    assert gone() is None  # the cache keeps no layer alive


@settings(max_examples=25, deadline=None, derandomize=True)
@given(scenes(min_buildings=4, max_buildings=16, tall_share=0.8), st.sampled_from([70.0, 100.0]))
def test_the_dense_graph_path_is_clear_from_start_to_goal(scene: Scene, altitude_m: float) -> None:
    """With every graph treated as dense (the city's cached edges and the leg's own), a path
    found runs from start to goal on segments the leg's checker finds clear."""
    layer = scene.index.layer(5.0)
    checker = AirspaceChecker.for_leg(layer, MARGINS, 120.0, scene.start, scene.goal)
    start, goal = scene.start[:2], scene.goal[:2]
    with mock.patch.object(visibility, "DENSE_NODES", 0):
        path = shortest_level_path(checker, start, goal, altitude_m, 0.5, math.inf)
    if path is None:
        return
    assert path[0] == start and path[-1] == goal
    for a, b in itertools.pairwise(path):
        assert checker.segment_clear((*a, altitude_m), (*b, altitude_m))
