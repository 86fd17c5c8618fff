"""Fly-around and fly-over waypoints (paper 4.2.3): the geometry, nothing about search.

All ellipse work happens in the ellipse's own unit-circle frame (`core.airspace.ellipse`): there
tangents from a point, and the corner where the origin tangent meets the end tangent, are
closed-form.
"""

from __future__ import annotations

import math

from core.airspace.ellipse import Ellipse


def _tangent_angles(u: float, v: float) -> tuple[float, float] | None:
    """Angles (on the unit circle) of the two tangent points seen from (u, v), or None when
    the point is inside the circle."""
    rho = math.hypot(u, v)
    if rho <= 1.0 + 1e-9:
        return None
    base = math.atan2(v, u)
    spread = math.acos(1.0 / rho)
    return base + spread, base - spread


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def fly_around_points(
    ellipse: Ellipse,
    origin: tuple[float, float],
    target: tuple[float, float],
    side: int,
    max_corner_deg: float = 60.0,
) -> list[tuple[float, float]] | None:
    """Waypoints that take a straight path from `origin` to `target` around `ellipse` on one
    side (+1: the ellipse on the right, i.e. pass on the left; -1: the other way).

    The origin tangent and the end tangent on that side meet at one corner (rules 1-4 of the
    paper choose between the two sides). Where they meet at a sharp angle, far from the
    ellipse, the corner is replaced by a chain of tangent lines, each turning at most
    `max_corner_deg`, so the waypoints stay close to the obstacle. None when either point is
    inside the ellipse.
    """
    o = ellipse.to_unit(*origin)
    t = ellipse.to_unit(*target)
    from_origin = _tangent_angles(*o)
    from_target = _tangent_angles(*t)
    if from_origin is None or from_target is None:
        return None
    # In the unit frame, walking from origin to target, the tangent point more to the left of
    # the walking direction belongs to the left pass (side +1).
    heading = math.atan2(t[1] - o[1], t[0] - o[0])
    cross_o = [math.sin(a - heading) for a in from_origin]
    cross_t = [math.sin(a - heading) for a in from_target]
    if side > 0:
        start = from_origin[0] if cross_o[0] >= cross_o[1] else from_origin[1]
        end = from_target[0] if cross_t[0] >= cross_t[1] else from_target[1]
    else:
        start = from_origin[0] if cross_o[0] < cross_o[1] else from_origin[1]
        end = from_target[0] if cross_t[0] < cross_t[1] else from_target[1]
    # Sweep on the circle from the origin's tangent point to the target's: passing on the
    # left of the circle runs clockwise around it, passing on the right counter-clockwise.
    sweep = _wrap(end - start)
    if side > 0 and sweep > 0:
        sweep -= 2.0 * math.pi
    if side < 0 and sweep < 0:
        sweep += 2.0 * math.pi
    if abs(sweep) < 1e-9:
        # Both tangents touch at the same point: the path grazes the ellipse; go via the
        # point just outside it.
        u, v = math.cos(start) * 1.0, math.sin(start) * 1.0
        return [ellipse.from_unit(u, v)]
    pieces = max(1, math.ceil(abs(math.degrees(sweep)) / max_corner_deg))
    step = sweep / pieces
    # Consecutive tangent lines at angles a and a + step meet at radius 1 / cos(step / 2),
    # at the mid angle.
    radius = 1.0 / math.cos(step / 2.0)
    points = []
    for k in range(pieces):
        mid = start + (k + 0.5) * step
        points.append(ellipse.from_unit(radius * math.cos(mid), radius * math.sin(mid)))
    return points


def line_crossing(
    ellipse: Ellipse, origin: tuple[float, float], target: tuple[float, float]
) -> tuple[float, float] | None:
    """Where the line origin -> target enters and leaves the ellipse, as fractions of the
    segment (may fall outside [0, 1]); None when the line misses it. The fly-over pair P, Q
    sits above these two points (paper Fig. 7)."""
    o = ellipse.to_unit(*origin)
    t = ellipse.to_unit(*target)
    du, dv = t[0] - o[0], t[1] - o[1]
    qa = du * du + dv * dv
    if qa < 1e-18:
        return None
    qb = 2.0 * (o[0] * du + o[1] * dv)
    qc = o[0] * o[0] + o[1] * o[1] - 1.0
    disc = qb * qb - 4.0 * qa * qc
    if disc <= 0:
        return None
    root = math.sqrt(disc)
    return (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)


def polygon_fly_around(
    hull: list[tuple[float, float]],
    origin: tuple[float, float],
    target: tuple[float, float],
    side: int,
    min_turn_deg: float = 3.0,
) -> list[tuple[float, float]] | None:
    """Waypoints that take a straight path from `origin` to `target` around a convex polygon
    (counter-clockwise vertices) on one side (+1: pass on the left, as in `fly_around_points`).

    The shortest way round a convex obstacle runs from the origin's tangent vertex along the
    boundary to the target's tangent vertex; vertices where the boundary hardly turns are
    dropped. Used for clusters of envelopes too close to pass between, and for the exact zone
    of a building the leg starts or ends next to. None when either point is inside.
    """
    n = len(hull)
    if n < 3:
        return None
    ox, oy = origin
    tx, ty = target
    if _inside_convex(hull, ox, oy) or _inside_convex(hull, tx, ty):
        return None
    forward = math.atan2(ty - oy, tx - ox)
    backward = math.atan2(oy - ty, ox - tx)
    seen_from_origin = [_wrap(math.atan2(y - oy, x - ox) - forward) for x, y in hull]
    seen_from_target = [_wrap(math.atan2(y - ty, x - tx) - backward) for x, y in hull]
    if side > 0:
        first = max(range(n), key=lambda i: seen_from_origin[i])
        last = min(range(n), key=lambda i: seen_from_target[i])
        step = -1
    else:
        first = min(range(n), key=lambda i: seen_from_origin[i])
        last = max(range(n), key=lambda i: seen_from_target[i])
        step = 1
    chain = [first]
    i = first
    while i != last and len(chain) <= n:
        i = (i + step) % n
        chain.append(i)
    points = [hull[k] for k in chain]
    kept = [points[0]]
    for k in range(1, len(points) - 1):
        a, b, c = kept[-1], points[k], points[k + 1]
        turn = abs(
            _wrap(math.atan2(c[1] - b[1], c[0] - b[0]) - math.atan2(b[1] - a[1], b[0] - a[0]))
        )
        if math.degrees(turn) >= min_turn_deg:
            kept.append(b)
    if len(points) > 1:
        kept.append(points[-1])
    return kept


def _inside_convex(hull: list[tuple[float, float]], x: float, y: float) -> bool:
    n = len(hull)
    for k in range(n):
        (x0, y0), (x1, y1) = hull[k], hull[(k + 1) % n]
        if (x1 - x0) * (y - y0) - (y1 - y0) * (x - x0) < 0.0:
            return False
    return True


def ellipse_polygon(ellipse: Ellipse, sides: int = 8) -> list[tuple[float, float]]:
    """Vertices (counter-clockwise) of a polygon circumscribing the ellipse: the image of a
    regular polygon circumscribing the unit circle."""
    radius = 1.0 / math.cos(math.pi / sides)
    return [
        ellipse.from_unit(
            radius * math.cos(2 * math.pi * k / sides), radius * math.sin(2 * math.pi * k / sides)
        )
        for k in range(sides)
    ]
