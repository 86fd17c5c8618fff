"""The airspace checker: its three rules against brute force over every envelope, string
pulling's invariants, and the keep-out extension point."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from core import AirspaceChecker, Building, Margins, ObstacleIndex, pull_taut
from core.airspace.obstacles import EnvelopeLayer
from tests.support.scenes import Scene, scenes

CHECKS = settings(max_examples=40, deadline=None, derandomize=True)
MARGINS = Margins(grow_m=3.75, hard_m=0.75, top_m=1.75)
CEILING_M = 120.0


def _inside(layer: EnvelopeLayer, points: np.ndarray, grow: float, top: float) -> np.ndarray:
    """(points x envelopes) whether each point is inside each envelope grown by `grow` (its top
    by `top`): the envelope test written out here, independently of the layer's."""
    dx = points[:, None, 0] - layer.cx[None, :]
    dy = points[:, None, 1] - layer.cy[None, :]
    c, s = layer.cos[None, :], layer.sin[None, :]
    u = (dx * c + dy * s) / (layer.a[None, :] + grow)
    v = (dy * c - dx * s) / (layer.b[None, :] + grow)
    result: np.ndarray = (u * u + v * v < 1.0) & (points[:, None, 2] < layer.top[None, :] + top)
    return result


def _random_points(rng: np.random.Generator, count: int) -> np.ndarray:
    return np.column_stack(
        [rng.uniform(-350, 350, count), rng.uniform(-350, 350, count), rng.uniform(0, 170, count)]
    )


@CHECKS
@given(scenes(), st.integers(0, 2**31 - 1))
def test_points_and_samples_are_judged_as_brute_force_judges_them(scene: Scene, seed: int) -> None:
    layer = scene.index.layer(5.0)
    checker = AirspaceChecker(layer, MARGINS, CEILING_M)
    points = _random_points(np.random.default_rng(seed), 200)
    hard = _inside(layer, points, MARGINS.hard_m, MARGINS.top_m).any(axis=1)
    expected = ~hard & (points[:, 2] <= CEILING_M)
    assert [checker.point_clear(p) for p in points] == expected.tolist()
    flown = _inside(layer, points, MARGINS.hard_m, MARGINS.hard_m).any(axis=1)
    flown |= points[:, 2] > CEILING_M  # a flown sample over the ceiling is not clear either
    for k in range(0, 200, 20):
        chunk = points[k : k + 20]
        assert checker.samples_clear(chunk) == (not flown[k : k + 20].any())


@CHECKS
@given(scenes(), st.integers(0, 2**31 - 1))
def test_a_clear_segment_keeps_every_margin_it_owes(scene: Scene, seed: int) -> None:
    """Sound against dense sampling: along a clear segment no point comes within the hard
    margin of any envelope, nor within the search margin of one that holds neither end; and a
    segment that dips 5 cm into the search margin of an envelope holding neither end is never
    clear (the grazing boundary in between is left to rounding)."""
    layer = scene.index.layer(5.0)
    checker = AirspaceChecker(layer, MARGINS, CEILING_M)
    rng = np.random.default_rng(seed)
    ends = _random_points(rng, 60)
    t = np.linspace(0.0, 1.0, 801)[:, None]
    for p0, p1 in itertools.pairwise(ends):
        samples = p0 + t * (p1 - p0)
        holds_end = _inside(layer, np.array([p0, p1]), MARGINS.grow_m, MARGINS.top_m).any(axis=0)
        in_hard = _inside(layer, samples, MARGINS.hard_m, MARGINS.top_m).any()
        deep = _inside(layer, samples, MARGINS.grow_m - 0.05, MARGINS.top_m - 0.05)
        in_grow = deep[:, ~holds_end].any()
        clear = checker.segment_clear(tuple(p0), tuple(p1))
        if clear:
            assert not in_hard and not in_grow
        if in_grow or _inside(layer, samples, MARGINS.hard_m - 0.05, MARGINS.top_m - 0.05).any():
            assert not clear


@st.composite
def jump_relations(draw: st.DrawFn) -> tuple[int, set[tuple[int, int]], int | None]:
    count = draw(st.integers(0, 25))
    pairs = [(i, j) for i in range(count) for j in range(i + 2, count)]
    allowed = set(draw(st.lists(st.sampled_from(pairs), unique=True))) if pairs else set()
    return count, allowed, draw(st.one_of(st.none(), st.integers(2, 10)))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(jump_relations())
def test_pull_taut_is_a_greedy_farthest_jump_subsequence(
    relation: tuple[int, set[tuple[int, int]], int | None],
) -> None:
    count, allowed, lookahead = relation
    kept = pull_taut(count, lambda i, j: (i, j) in allowed, lookahead)
    if count == 0:
        assert kept == []
        return
    assert kept[0] == 0 and kept[-1] == count - 1
    assert all(a < b for a, b in itertools.pairwise(kept))
    reach = count if lookahead is None else lookahead
    for i, j in itertools.pairwise(kept):
        assert j == i + 1 or (i, j) in allowed
        farther = range(j + 1, min(count - 1, i + reach) + 1)
        assert not any((i, k) in allowed for k in farther)  # the farthest allowed jump


@CHECKS
@given(scenes(), st.integers(0, 2**31 - 1), st.booleans())
def test_pulled_taut_polylines_are_clear_subsequences_never_longer(
    scene: Scene, seed: int, level: bool
) -> None:
    layer = scene.index.layer(5.0)
    checker = AirspaceChecker(layer, MARGINS, CEILING_M)
    rng = np.random.default_rng(seed)
    # A random walk of clear segments at cruise altitude (some steps climb, unless level).
    walk = [(-300.0, float(rng.uniform(-250, 250)), 100.0)]
    for _ in range(200):
        x, y, z = walk[-1]
        step = rng.normal(0.0, 25.0, 2)
        dz = 0.0 if level or rng.random() < 0.7 else float(rng.uniform(-10, 10))
        nxt = (x + abs(step[0]), y + step[1], min(CEILING_M, max(60.0, z + dz)))
        if checker.point_clear(nxt) and checker.segment_clear(walk[-1], nxt):
            walk.append(nxt)
    pulled = checker.pull_taut(walk, level_only=not level)
    assert pulled[0] == walk[0] and pulled[-1] == walk[-1]
    positions = [walk.index(p) for p in pulled]
    assert positions == sorted(set(positions))  # a subsequence
    assert all(checker.segment_clear(a, b) for a, b in itertools.pairwise(pulled))
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(walk))
    assert sum(math.dist(a, b) for a, b in itertools.pairwise(pulled)) <= length + 1e-9


def test_equal_margins_mean_no_relaxation_near_the_ends() -> None:
    """With hard_m == grow_m (the baselines' rule) a segment leaving an envelope's margin is
    not clear; with a smaller hard margin it is."""
    layer = ObstacleIndex([Building(box(-10, -10, 10, 10), 100.0, "t")]).layer(5.0)
    edge = float(layer.a[0])
    start, goal = (edge + 2.0, 0.0, 60.0), (edge + 200.0, 0.0, 60.0)
    assert AirspaceChecker(layer, Margins(3.75, 0.75, 1.75), CEILING_M).segment_clear(start, goal)
    assert not AirspaceChecker(layer, Margins(3.75, 3.75, 1.75), CEILING_M).segment_clear(
        start, goal
    )


def test_nothing_above_the_ceiling_is_clear() -> None:
    checker = AirspaceChecker(ObstacleIndex([]).layer(5.0), MARGINS, CEILING_M)
    assert checker.point_clear((0.0, 0.0, CEILING_M))
    assert not checker.point_clear((0.0, 0.0, CEILING_M + 0.01))
    assert not checker.segment_clear((0.0, 0.0, 60.0), (100.0, 0.0, CEILING_M + 1.0))


def test_margins_validate_themselves() -> None:
    with pytest.raises(ValueError):
        Margins(grow_m=1.0, hard_m=2.0, top_m=1.0)
    with pytest.raises(ValueError):
        Margins(grow_m=math.nan, hard_m=0.0, top_m=1.0)
