"""`building_envelopes` gives each building exactly the envelopes the planner's layer keeps
clear of, whatever buildings it is asked about together."""

from __future__ import annotations

import numpy as np
from shapely.geometry import MultiPolygon, Polygon, box

from core.airspace.obstacles import ObstacleIndex, building_envelopes
from core.leg.planner import plan_leg
from core.model import Building, LegResult, PlanningParams, Vehicle

L_BLOCK = Polygon([(0, 0), (150, 0), (150, 20), (20, 20), (20, 110), (0, 110)])
"""A bent block (150 m by 110 m): one ellipse around it would swallow the street inside the
bend, so the planner splits it."""


def _city() -> list[Building]:
    return [
        Building(box(-100, -100, -70, -70), 30.0, "square"),
        Building(L_BLOCK, 40.0, "bent"),
        Building(box(200, 0, 400, 12), 25.0, "straight"),
    ]


def test_parts_are_the_layers_envelopes_of_each_owner() -> None:
    buildings = _city()
    layer = ObstacleIndex(buildings).layer(5.0)
    parts = building_envelopes(buildings, 5.0)
    for owner, envelopes in enumerate(parts):
        held = [layer.envelopes[i] for i in np.flatnonzero(layer.owner == owner)]
        assert list(envelopes) == held
    assert [len(p) for p in parts] == [1, 2, 1]  # the bent block is split in two


def test_any_subset_gives_the_same_parts() -> None:
    buildings = _city()
    whole = building_envelopes(buildings, 10.0)
    assert building_envelopes(buildings[1:2], 10.0) == [whole[1]]
    assert building_envelopes([], 10.0) == []


def test_a_sliver_footprint_still_gets_an_envelope() -> None:
    """A valid footprint under 1e-6 m2 (1 m by 0.1 um) used to get no envelope at all: the
    planner flew through it and only the verifier caught it (UnsafePathError, a 500)."""
    sliver = Building(Polygon([(0, 0), (1, 0), (0, 1e-7)]), 80.0, "sliver")
    crumbs = Building(
        MultiPolygon([box(100, 0, 130, 30), Polygon([(200, 0), (201, 0), (200, 1e-7)])]),
        30.0,
        "crumbs",
    )
    parts = building_envelopes([sliver, crumbs], 5.0)
    assert len(parts[0]) == 1 and len(parts[1]) == 2
    anchors = [
        Building(box(x, y, x + 20, y + 20), 20.0, f"a{x}{y}")
        for x in (-220, 200)
        for y in (-220, 200)
    ]
    index = ObstacleIndex([*anchors, sliver])
    result = plan_leg(
        (-150.0, 0.0, 0.0),
        (150.0, 0.0, 0.0),
        index,
        Vehicle(),
        PlanningParams(time_budget_s=5.0),
        0.0,
    )
    assert isinstance(result, LegResult)
