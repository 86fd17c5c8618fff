"""Whether a point is usable as a stop: a leg's start or goal, a depot, a customer, a charging
station. The one judgement the planner and the service both apply, so that a depot the service
accepts is a start the planner accepts."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from core.airspace.obstacles import ObstacleIndex

VERIFY_SLACK_M = 0.2
"""Extra distance a stop must keep beyond the safety distance, so that the verifier's
conservative bound (it densifies the path and subtracts half its spacing) still passes next to
it."""


@dataclass(frozen=True)
class StopCheck:
    """The judgement of one stop point."""

    usable: bool
    """Whether it keeps the safety distance (and the verifier's slack) from every building."""
    clearance_m: float
    """Exact distance to the nearest building's prism, capped at the safety distance + 1 m."""
    building_id: str | None
    """The nearest building within that reach (the one in the way, when not usable)."""


def check_stop(index: ObstacleIndex, point: Sequence[float], safety_distance_m: float) -> StopCheck:
    """Judge `point` ((x, y, z) local metres, z above the ground) as a stop for legs flown at
    `safety_distance_m` from the buildings of `index`."""
    clearance, nearest = index.clearance(point, safety_distance_m + 1.0)
    return StopCheck(
        usable=not clearance < safety_distance_m + VERIFY_SLACK_M,
        clearance_m=clearance,
        building_id=index.building_ids[nearest] if nearest is not None else None,
    )
