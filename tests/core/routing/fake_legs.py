"""A stand-in for core.leg.planner.plan_leg: circular "buildings", detours that cost more
than the straight-line estimate, energies from core.energy on the leg's own samples."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from core.energy import path_energy_wh, path_length_m
from core.model import (
    ClearanceReport,
    Configuration,
    FailureReason,
    LegFailure,
    LegResult,
    PlanningParams,
    Vehicle,
)


@dataclass
class FakeLegPlanner:
    """Flies up to cruise altitude, through a side waypoint `detour` times the half-length
    off the straight line, and down. Starting or ending within `zones` (x, y, radius) fails
    as a safety-zone violation, within `walled` (a courtyard no leg gets out of) as blocked."""

    detour: float = 0.3
    zones: tuple[tuple[float, float, float], ...] = ()
    walled: tuple[tuple[float, float, float], ...] = ()
    calls: list[tuple[tuple[float, ...], tuple[float, ...], float]] = field(default_factory=list)

    def __call__(
        self,
        start: tuple[float, float, float],
        goal: tuple[float, float, float],
        obstacles: object,  # noqa: ARG002 (the leg planner's signature)
        vehicle: Vehicle,
        params: PlanningParams,
        payload_kg: float,
    ) -> LegResult | LegFailure:
        self.calls.append((start, goal, payload_kg))
        for name, point in (("start", start), ("goal", goal)):
            for x, y, r in self.zones:
                if math.hypot(point[0] - x, point[1] - y) < r:
                    reason = (
                        FailureReason.START_IN_SAFETY_ZONE
                        if name == "start"
                        else FailureReason.GOAL_IN_SAFETY_ZONE
                    )
                    return LegFailure(reason, f"{name} inside a safety zone", "b1")
        for x, y, r in self.walled:
            if any(math.hypot(p[0] - x, p[1] - y) < r for p in (start, goal)):
                return LegFailure(FailureReason.BLOCKED, "walled in", "b2")
        z = params.cruise_altitude_m
        sx, sy, gx, gy = start[0], start[1], goal[0], goal[1]
        half = math.hypot(gx - sx, gy - sy) / 2
        nx, ny = (-(gy - sy), gx - sx) if half > 0 else (0.0, 0.0)
        norm = max(math.hypot(nx, ny), 1e-12)
        side = self.detour * half
        mid = ((sx + gx) / 2 + nx / norm * side, (sy + gy) / 2 + ny / norm * side)
        corners = np.array(
            [[sx, sy, 0], [sx, sy, z], [*mid, z], [gx, gy, z], [gx, gy, 0]], dtype=float
        )
        samples = _densify(corners, params.sample_step_m)
        length = path_length_m(samples)
        return LegResult(
            waypoints=tuple(Configuration(*p) for p in corners),
            samples=samples,
            length_m=length,
            energy_wh=path_energy_wh(samples, vehicle, payload_kg),
            duration_s=length / vehicle.cruise_speed_mps,
            decisions=(),
            report=ClearanceReport(10.0, None, 0.0, 0.0, -90.0, 90.0, 0.0, z),
        )


def _densify(corners: np.ndarray, step: float) -> np.ndarray:
    pieces = []
    for a, b in itertools.pairwise(corners):
        n = max(math.ceil(float(np.linalg.norm(b - a)) / step), 1)
        pieces.append(a + (b - a) * np.linspace(0, 1, n + 1)[:-1, None])
    pieces.append(corners[-1:])
    return np.vstack(pieces)
