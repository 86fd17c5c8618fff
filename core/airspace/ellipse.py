"""Ellipses in the plane, and the one map every question about an ellipse is asked in.

The affine map that sends an ellipse to the unit circle keeps lines, tangency and
intersections, so "is this point inside", "where does this segment enter", "which tangents
reach this point" all become questions about the unit circle there. Every envelope query, the
waypoint geometry and the benchmark's potential field use `unit_frame`; nothing else writes
the map out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, overload

from core.model import FloatArray


@overload
def unit_frame(
    dx: float, dy: float, cos: float, sin: float, a: float, b: float
) -> tuple[float, float]: ...
@overload
def unit_frame(
    dx: FloatArray,
    dy: FloatArray,
    cos: FloatArray | float,
    sin: FloatArray | float,
    a: FloatArray | float,
    b: FloatArray | float,
) -> tuple[FloatArray, FloatArray]: ...
def unit_frame(dx: Any, dy: Any, cos: Any, sin: Any, a: Any, b: Any) -> tuple[Any, Any]:
    """Offsets (dx, dy) from an ellipse's centre, in the frame where that ellipse (semi-axes
    `a` along the direction (cos, sin), `b` across it) is the unit circle: a point is inside
    iff u^2 + v^2 < 1. Floats or numpy arrays (broadcast), with the same arithmetic either way,
    so a scalar and a vectorised query agree to the last bit."""
    return (dx * cos + dy * sin) / a, (-dx * sin + dy * cos) / b


@dataclass(frozen=True)
class Ellipse:
    """An ellipse in the plane: centre, semi-axes (grown by whatever margin the caller wants)
    and the direction (cos, sin) of the first axis."""

    cx: float
    cy: float
    a: float
    b: float
    cos: float
    sin: float

    def to_unit(self, x: float, y: float) -> tuple[float, float]:
        return unit_frame(x - self.cx, y - self.cy, self.cos, self.sin, self.a, self.b)

    def from_unit(self, u: float, v: float) -> tuple[float, float]:
        du, dv = u * self.a, v * self.b
        return (self.cx + du * self.cos - dv * self.sin, self.cy + du * self.sin + dv * self.cos)

    def contains(self, x: float, y: float) -> bool:
        u, v = self.to_unit(x, y)
        return u * u + v * v < 1.0
