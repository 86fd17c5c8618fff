"""Planar and 3D Dubins paths (seed paper Section 4.2.2; Vana et al., ICRA 2020).

Pure computation with `math` on the hot path (no numpy until a path is sampled), because the
leg planner evaluates thousands of candidate connections per leg.

Planar part: the six Dubins words between (x, y, heading) poses, built from the turning circles'
centres (headings in radians, counter-clockwise from +x).

3D part: Vana's decoupling. The horizontal path is a planar Dubins path in the xy plane; the
vertical profile is a second planar Dubins problem in the (s, z) plane, where s is the arc length
of the horizontal path, from (0, z0, pitch0) to (L_h, z1, pitch1). In that plane the "heading" is
the flight-path angle and arc length is the 3D arc length, so a vertical arc of radius R_v turns
the pitch at d(pitch)/d(s3D) = 1/R_v. Only CSC vertical words whose arcs change the pitch
monotonically and whose straight pitch lies in [-max_descent, max_climb] are admissible (a CCC
profile would sweep more than pi of pitch).

Constraints guaranteed on every path (and on its samples, up to rounding):
  * curvature of the xy projection, per metre of horizontal arc, <= 1/R_h (every horizontal arc
    has radius >= R_h);
  * vertical curvature d(pitch)/d(s3D) <= 1/R_v;
  * pitch within [-max_descent, max_climb] everywhere.
Because the constraints are stated separately, the horizontal radius is not coupled to R_v as in
Vana's paper or OMPL's `VanaStateSpace`, which bound the total 3D curvature instead
(1/r_h^2 + 1/r_v^2 = 1/rho^2). The horizontal turn rate per metre of 3D arc is cos(pitch)/r_h, so
the total 3D curvature here is at most sqrt(1/R_v^2 + 1/R_h^2); a caller that needs a bound rho on
the total curvature passes R_h, R_v with 1/R_h^2 + 1/R_v^2 <= 1/rho^2.

High-altitude case: when the climb (or descent) cannot be flown within the shortest horizontal
path, the vertical problem is infeasible. Its feasible horizontal lengths contain the half-line
[L*, inf), where L* is the horizontal extent of "arc to the pitch limit, straight at the pitch
limit, arc to the goal pitch", computed in closed form (below L* only rare short windows exist,
where two vertical arcs alone fit; they are not searched). Since the vertical profile depends on the
horizontal path only through its length, every horizontal path of length exactly L* gives the same
3D length, and the shortest 3D path of this decomposition is obtained by lengthening the
horizontal path to L*:
  * by a deficit under one full turn: Vana's horizontal-radius increase (expansion, then
    regula falsi on the radius) - the paper's local refinement of the radius reduces, with R_v
    fixed, to finding the smallest radius whose horizontal length reaches L*; when the shortest
    length jumps past L* + 2 pi R_h at that radius, one full turn of radius R_h is used instead;
  * by a full turn or more: k full turns of radius in [R_h, 2 R_h) at the start (a helix, as in
    Owen et al.'s Dubins airplane), exact in closed form and local, which matters among buildings.
  * if the radius increase cannot lengthen the path enough (goal straight ahead with the same
    heading, where every radius gives the same straight line), one full turn of radius R_h is
    added instead; that overshoots L* by less than 2 pi R_h (a known, small sub-optimality).

Distance properties: the 3D Dubins length is not symmetric (d(a, b) != d(b, a) in general) and
the space is not a metric space, as OMPL documents for its Owen/Vana state spaces; with symmetric
pitch limits d(a, b) equals d(reverse(b), reverse(a)), where reverse turns the heading by pi and
negates the pitch (flying the same curve backwards). Callers must not use it where a metric is
assumed (e.g. triangle-inequality pruning).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from core.model import Configuration, check_deadline

FloatArray = NDArray[np.float64]

Word = Literal["LSL", "RSR", "LSR", "RSL", "RLR", "LRL"]
WORDS: tuple[Word, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")

_TWO_PI = 2.0 * math.pi
_ANGLE_EPS = 1e-7
"""Turns smaller than this (or within it of a full turn) are rounding noise: taken as zero so that
a straight-ahead goal never gets a spurious full loop. Near-tangent circles make the straight's
direction ill-conditioned (about 1e-8 rad of noise), hence not 1e-12."""
_LENGTH_EPS = 1e-9
"""Relative to the radius: centre distances this small are rounding noise (coincident circles
have no direction between them; tangent circles must not lose their LSR/RSL word)."""
_PITCH_EPS = 1e-9
"""Slack on the pitch limits for rounding in the vertical solver (radians)."""

# Segment tuples in radians-or-metres: (first turn angle rad, middle, last turn angle rad), where
# the middle is a length in metres for CSC words and an angle in radians for CCC words.
_Segs = tuple[float, float, float]

# Turn direction of each segment of each word: +1 left (counter-clockwise), -1 right, 0 straight.
_TURNS: dict[str, tuple[int, int, int]] = {
    "LSL": (1, 0, 1),
    "RSR": (-1, 0, -1),
    "LSR": (1, 0, -1),
    "RSL": (-1, 0, 1),
    "RLR": (-1, 1, -1),
    "LRL": (1, -1, 1),
}


def _mod2pi(angle: float) -> float:
    a = angle % _TWO_PI
    if a > _TWO_PI - _ANGLE_EPS or a < _ANGLE_EPS:
        return 0.0
    return a


# --- planar words -------------------------------------------------------------------------------
# Each word takes the start (x0, y0, h0) and goal (x1, y1, h1) with sines/cosines precomputed, and
# returns (length_m, (t, m, q)) with t, q turn angles in radians and m the middle segment (metres
# for CSC, radians for CCC), or None when the word does not exist. Circle centres: the left circle
# of a pose is at its left, p + r (-sin h, cos h); the right one at p + r (sin h, -cos h).


def _lsl(
    x0: float,
    y0: float,
    s0: float,
    c0: float,
    h0: float,
    x1: float,
    y1: float,
    s1: float,
    c1: float,
    h1: float,
    r: float,
) -> tuple[float, _Segs]:
    vx = (x1 - r * s1) - (x0 - r * s0)
    vy = (y1 + r * c1) - (y0 + r * c0)
    d = math.hypot(vx, vy)
    phi = math.atan2(vy, vx) if d > _LENGTH_EPS * r else h0
    t = _mod2pi(phi - h0)
    q = _mod2pi(h1 - phi)
    return r * (t + q) + d, (t, d, q)


def _rsr(
    x0: float,
    y0: float,
    s0: float,
    c0: float,
    h0: float,
    x1: float,
    y1: float,
    s1: float,
    c1: float,
    h1: float,
    r: float,
) -> tuple[float, _Segs]:
    vx = (x1 + r * s1) - (x0 + r * s0)
    vy = (y1 - r * c1) - (y0 - r * c0)
    d = math.hypot(vx, vy)
    phi = math.atan2(vy, vx) if d > _LENGTH_EPS * r else h0
    t = _mod2pi(h0 - phi)
    q = _mod2pi(phi - h1)
    return r * (t + q) + d, (t, d, q)


def _lsr(
    x0: float,
    y0: float,
    s0: float,
    c0: float,
    h0: float,
    x1: float,
    y1: float,
    s1: float,
    c1: float,
    h1: float,
    r: float,
) -> tuple[float, _Segs] | None:
    # Left circle of the start to the right circle of the goal by an inner tangent: in the frame
    # of the straight's heading phi the centre offset is (l, -2r).
    vx = (x1 + r * s1) - (x0 - r * s0)
    vy = (y1 - r * c1) - (y0 + r * c0)
    l2 = vx * vx + vy * vy - 4.0 * r * r
    if l2 < 0.0:
        if l2 < -_LENGTH_EPS * r * r:
            return None
        l2 = 0.0  # tangent circles, up to rounding
    ls = math.sqrt(l2)
    phi = math.atan2(vy, vx) + math.atan2(2.0 * r, ls)
    t = _mod2pi(phi - h0)
    q = _mod2pi(phi - h1)
    return r * (t + q) + ls, (t, ls, q)


def _rsl(
    x0: float,
    y0: float,
    s0: float,
    c0: float,
    h0: float,
    x1: float,
    y1: float,
    s1: float,
    c1: float,
    h1: float,
    r: float,
) -> tuple[float, _Segs] | None:
    vx = (x1 - r * s1) - (x0 + r * s0)
    vy = (y1 + r * c1) - (y0 - r * c0)
    l2 = vx * vx + vy * vy - 4.0 * r * r
    if l2 < 0.0:
        if l2 < -_LENGTH_EPS * r * r:
            return None
        l2 = 0.0  # tangent circles, up to rounding
    ls = math.sqrt(l2)
    phi = math.atan2(vy, vx) - math.atan2(2.0 * r, ls)
    t = _mod2pi(h0 - phi)
    q = _mod2pi(h1 - phi)
    return r * (t + q) + ls, (t, ls, q)


def _ccc(
    ax: float, ay: float, bx: float, by: float, h0: float, h1: float, r: float, first: int
) -> tuple[float, _Segs] | None:
    """Both CCC paths between end circles centred at a and b turning `first` (+1 L, -1 R); the
    middle circle touches both, on either side of the centre line. The shorter one is returned
    (the classical formula keeps only the one whose middle arc exceeds pi; taking the minimum is
    never worse)."""
    vx = bx - ax
    vy = by - ay
    d2 = vx * vx + vy * vy
    if d2 > 16.0 * r * r * (1.0 + _LENGTH_EPS):
        return None
    d = math.sqrt(d2)
    if d > 0.0:
        ux, uy = vx / d, vy / d
    else:
        ux, uy = math.cos(h0), math.sin(h0)
    off = math.sqrt(max(16.0 * r * r - d2, 0.0)) / 2.0
    best: tuple[float, _Segs] | None = None
    for side in (1.0, -1.0):
        mx = ax + vx / 2.0 - side * off * uy
        my = ay + vy / 2.0 + side * off * ux
        # unit vectors from the first centre to the middle one, and from the middle to the last
        px, py = (mx - ax) / (2.0 * r), (my - ay) / (2.0 * r)
        wx, wy = (bx - mx) / (2.0 * r), (by - my) / (2.0 * r)
        if first > 0:  # LRL: contact a on a left circle, contact b on a right circle
            ha = math.atan2(px, -py)
            hb = math.atan2(-wx, wy)
            t = _mod2pi(ha - h0)
            m = _mod2pi(ha - hb)
            q = _mod2pi(h1 - hb)
        else:  # RLR
            ha = math.atan2(-px, py)
            hb = math.atan2(wx, -wy)
            t = _mod2pi(h0 - ha)
            m = _mod2pi(hb - ha)
            q = _mod2pi(hb - h1)
        length = r * (t + m + q)
        if best is None or length < best[0]:
            best = (length, (t, m, q))
    return best


def _word(
    word: str, x0: float, y0: float, h0: float, x1: float, y1: float, h1: float, r: float
) -> tuple[float, _Segs] | None:
    s0, c0, s1, c1 = math.sin(h0), math.cos(h0), math.sin(h1), math.cos(h1)
    if word == "LSL":
        return _lsl(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
    if word == "RSR":
        return _rsr(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
    if word == "LSR":
        return _lsr(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
    if word == "RSL":
        return _rsl(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
    if word == "RLR":
        return _ccc(x0 + r * s0, y0 - r * c0, x1 + r * s1, y1 - r * c1, h0, h1, r, -1)
    if word == "LRL":
        return _ccc(x0 - r * s0, y0 + r * c0, x1 - r * s1, y1 + r * c1, h0, h1, r, 1)
    raise ValueError(f"unknown Dubins word {word!r}")


def _shortest(
    x0: float, y0: float, h0: float, x1: float, y1: float, h1: float, r: float
) -> tuple[float, str, _Segs]:
    """Shortest of the six words, pruning by cheap lower bounds: a CSC word is at least as long
    as its straight, and CCC words exist only when the end circles are closer than 4r."""
    s0, c0, s1, c1 = math.sin(h0), math.cos(h0), math.sin(h1), math.cos(h1)
    best_len, best_segs = _lsl(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
    best_word = "LSL"
    cand = _rsr(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
    if cand[0] < best_len:
        best_len, best_segs = cand
        best_word = "RSR"
    for word, fn in (("LSR", _lsr), ("RSL", _rsl)):
        res = fn(x0, y0, s0, c0, h0, x1, y1, s1, c1, h1, r)
        if res is not None and res[0] < best_len:
            best_len, best_segs = res
            best_word = word
    rs0, rc0, rs1, rc1 = r * s0, r * c0, r * s1, r * c1
    # same-side circle centres (right, then left); CCC needs them within 4r and is >= pi r long
    if best_len > math.pi * r:
        for word, ax, ay, bx, by, first in (
            ("RLR", x0 + rs0, y0 - rc0, x1 + rs1, y1 - rc1, -1),
            ("LRL", x0 - rs0, y0 + rc0, x1 - rs1, y1 + rc1, 1),
        ):
            ccc = _ccc(ax, ay, bx, by, h0, h1, r, first)
            if ccc is not None and ccc[0] < best_len:
                best_len, best_segs = ccc
                best_word = word
    return best_len, best_word, best_segs


def _segments_m(word: str, segs: _Segs, r: float) -> tuple[float, float, float]:
    t, m, q = segs
    middle = m if word[1] == "S" else m * r
    return (t * r, middle, q * r)


def dubins_word_length(
    word: Word, start: tuple[float, float, float], goal: tuple[float, float, float], radius_m: float
) -> float | None:
    """Length (m) of the planar Dubins path of the given word from `start` to `goal`, each
    (x, y, heading_rad), with turning radius `radius_m`; None when the word cannot connect them
    (LSR/RSL with overlapping circles, CCC with end circles more than 4r apart)."""
    res = _word(word, start[0], start[1], start[2], goal[0], goal[1], goal[2], radius_m)
    return None if res is None else res[0]


def dubins_word_segments(
    word: Word, start: tuple[float, float, float], goal: tuple[float, float, float], radius_m: float
) -> tuple[float, float, float] | None:
    """Arc lengths (m) of the three segments of the given word, or None when it does not exist."""
    res = _word(word, start[0], start[1], start[2], goal[0], goal[1], goal[2], radius_m)
    return None if res is None else _segments_m(word, res[1], radius_m)


def dubins_shortest(
    start: tuple[float, float, float], goal: tuple[float, float, float], radius_m: float
) -> tuple[float, Word, tuple[float, float, float]]:
    """Shortest planar Dubins path: (length m, word, three segment lengths m)."""
    length, word, segs = _shortest(
        start[0], start[1], start[2], goal[0], goal[1], goal[2], radius_m
    )
    return length, word, _segments_m(word, segs, radius_m)  # type: ignore[return-value]


# --- vertical profile ---------------------------------------------------------------------------


def _vertical(
    length_h: float, z0: float, g0: float, z1: float, g1: float, rv: float, lo: float, hi: float
) -> tuple[float, str, _Segs] | None:
    """Shortest admissible CSC profile in the (s, z) plane from (0, z0, g0) to (length_h, z1, g1).

    Admissible: the first arc reaches the straight's pitch without wrapping, that pitch is in
    [lo, hi], and the last arc reaches g1 without wrapping (so the pitch stays within the limits
    and s increases throughout)."""
    s0, c0, s1, c1 = math.sin(g0), math.cos(g0), math.sin(g1), math.cos(g1)
    hi_e = hi + _PITCH_EPS
    lo_e = lo - _PITCH_EPS
    best: tuple[float, str, _Segs] | None = None
    res = _lsl(0.0, z0, s0, c0, g0, length_h, z1, s1, c1, g1, rv)
    gs = g0 + res[1][0]
    if gs <= hi_e and gs + res[1][2] <= hi_e:
        best = (res[0], "LSL", res[1])
    res = _rsr(0.0, z0, s0, c0, g0, length_h, z1, s1, c1, g1, rv)
    gs = g0 - res[1][0]
    if gs >= lo_e and gs - res[1][2] >= lo_e and (best is None or res[0] < best[0]):
        best = (res[0], "RSR", res[1])
    opt = _lsr(0.0, z0, s0, c0, g0, length_h, z1, s1, c1, g1, rv)
    if opt is not None:
        gs = g0 + opt[1][0]
        if gs <= hi_e and gs - opt[1][2] >= lo_e and (best is None or opt[0] < best[0]):
            best = (opt[0], "LSR", opt[1])
    opt = _rsl(0.0, z0, s0, c0, g0, length_h, z1, s1, c1, g1, rv)
    if opt is not None:
        gs = g0 - opt[1][0]
        if gs >= lo_e and gs + opt[1][2] <= hi_e and (best is None or opt[0] < best[0]):
            best = (opt[0], "RSL", opt[1])
    return best


def _arc_ds_dz(ga: float, gb: float, rv: float) -> tuple[float, float]:
    """Horizontal and vertical extent of a vertical arc turning the pitch from ga to gb."""
    if gb >= ga:
        return rv * (math.sin(gb) - math.sin(ga)), rv * (math.cos(ga) - math.cos(gb))
    return rv * (math.sin(ga) - math.sin(gb)), rv * (math.cos(gb) - math.cos(ga))


def _min_vertical_length(dz: float, g0: float, g1: float, rv: float, lo: float, hi: float) -> float:
    """Least horizontal length L* at which the profile exists: arc to the pitch limit on the side
    the climb needs, straight at the limit, arc to g1. math.inf when that limit is zero."""
    ds_a, dz_a = _arc_ds_dz(g0, 0.0, rv)
    ds_b, dz_b = _arc_ds_dz(0.0, g1, rv)
    limit = hi if dz >= dz_a + dz_b else lo
    if limit == 0.0:
        return math.inf
    ds_a, dz_a = _arc_ds_dz(g0, limit, rv)
    ds_b, dz_b = _arc_ds_dz(limit, g1, rv)
    straight = (dz - dz_a - dz_b) / math.sin(limit)
    return ds_a + ds_b + max(straight, 0.0) * math.cos(limit)


def vertical_dubins_length(
    horizontal_length_m: float,
    dz_m: float,
    pitch0_rad: float,
    pitch1_rad: float,
    vertical_radius_m: float,
    max_climb_rad: float,
    max_descent_rad: float,
) -> float:
    """3D arc length of the vertical profile over a horizontal path of the given length (math.inf
    when no admissible profile exists). Exposed so tests can rebuild other decompositions, such as
    OMPL's coupled radii, from the same parts."""
    res = _vertical(
        horizontal_length_m,
        0.0,
        pitch0_rad,
        dz_m,
        pitch1_rad,
        vertical_radius_m,
        -max_descent_rad,
        max_climb_rad,
    )
    return math.inf if res is None else res[0]


# --- 3D solution --------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Solution:
    length: float
    h_length: float
    h_radius: float
    h_word: str
    h_segs: _Segs
    loops: int
    loop_radius: float
    v_word: str
    v_segs: _Segs


def _grow_radius(
    x0: float,
    y0: float,
    h0: float,
    x1: float,
    y1: float,
    h1: float,
    rh: float,
    length0: float,
    turn0: float,
    target: float,
) -> tuple[float, float, str, _Segs] | None:
    """Smallest radius whose shortest horizontal path is at least `target` long (Vana's
    high-altitude radius increase; the shortest length does not decrease with the radius).

    Root finding on f(r) - target: a first guess from the turning angle at `rh` (the length
    grows by about that angle per metre of radius), expansion until bracketed, then Illinois
    regula falsi, which converges in a handful of evaluations where bisection needs ~30. The
    shortest length can jump with the radius (an LSR or RSL word ceasing to exist): then the
    radius just past the jump is returned. None when the length stops growing (e.g. a goal
    straight ahead) or needs over 1000 x `rh`."""
    tol = 1e-7 + 1e-12 * target
    lo, glo = rh, length0 - target
    r = rh + (target - length0) / max(turn0, 0.05)
    hi, ghi = 0.0, 0.0
    best: tuple[float, float, str, _Segs] | None = None
    side = 0
    for _ in range(60):
        length, word, segs = _shortest(x0, y0, h0, x1, y1, h1, r)
        g = length - target
        if g >= 0.0:
            best = (r, length, word, segs)
            if g <= tol:
                return best
            if side == 1:
                glo *= 0.5
            hi, ghi, side = r, g, 1
        else:
            if best is None:
                if g <= glo + 1e-12 * target:
                    return None
                # secant extrapolation through (lo, glo) and (r, g), at least doubling the step
                step = max((r - lo) * (-g) / (g - glo), 2.0 * (r - lo))
                lo, glo = r, g
                r = lo + step
                if r > 1000.0 * rh:
                    return None
                continue
            if side == -1:
                ghi *= 0.5
            lo, glo, side = r, g, -1
        if best is not None:
            r = lo - glo * (hi - lo) / (ghi - glo)
            if not lo < r < hi:
                r = 0.5 * (lo + hi)
            if hi - lo <= 1e-7 * hi:  # a jump of the shortest length: nothing nearer exists
                return best
    return best


def _solve(
    start: Configuration, goal: Configuration, rh: float, rv: float, climb: float, descent: float
) -> _Solution | None:
    if not (rh > 0.0 and rv > 0.0 and math.isfinite(rh) and math.isfinite(rv)):
        raise ValueError("turning radii must be finite and > 0")
    if not (0.0 <= climb < math.pi / 2 and 0.0 <= descent < math.pi / 2):
        raise ValueError("pitch limits must be within [0, pi/2)")
    lo, hi = -descent, climb
    g0, g1 = start.pitch_rad, goal.pitch_rad
    if not (lo - _PITCH_EPS <= g0 <= hi + _PITCH_EPS and lo - _PITCH_EPS <= g1 <= hi + _PITCH_EPS):
        return None
    x0, y0, h0 = start.x, start.y, start.heading_rad
    x1, y1, h1 = goal.x, goal.y, goal.heading_rad
    z0, z1 = start.z, goal.z
    length0, word, segs = _shortest(x0, y0, h0, x1, y1, h1, rh)
    word0, segs0 = word, segs
    vert = _vertical(length0, z0, g0, z1, g1, rv, lo, hi)
    if vert is not None:
        return _Solution(vert[0], length0, rh, word, segs, 0, rh, vert[1], vert[2])
    target = _min_vertical_length(z1 - z0, g0, g1, rv, lo, hi)
    if not math.isfinite(target):
        return None
    # land strictly inside the feasible half-line despite rounding
    target = max(target, length0) * (1.0 + 1e-12) + 1e-9
    deficit = target - length0
    h_len, radius, loops, loop_radius = length0, rh, 0, rh
    if deficit >= _TWO_PI * rh:
        loops = int(deficit // (_TWO_PI * rh))
        loop_radius = deficit / (_TWO_PI * loops)
        h_len = length0 + _TWO_PI * loops * loop_radius
    else:
        turn0 = segs[0] + segs[2] + (0.0 if word[1] == "S" else segs[1])
        grown = _grow_radius(x0, y0, h0, x1, y1, h1, rh, length0, turn0, target)
        if grown is None:
            loops = 1
            h_len = length0 + _TWO_PI * rh
        else:
            radius, h_len, word, segs = grown
            if h_len > length0 + _TWO_PI * rh:
                # the radius crossed a jump of the shortest length: one full turn is shorter
                radius, h_len, word, segs, loops = rh, length0 + _TWO_PI * rh, word0, segs0, 1
    vert = _vertical(h_len, z0, g0, z1, g1, rv, lo, hi)
    if vert is None:
        return None
    return _Solution(vert[0], h_len, radius, word, segs, loops, loop_radius, vert[1], vert[2])


# --- sampling -----------------------------------------------------------------------------------

_Piece = tuple[int, float, float]  # (turn +1/0/-1, length m, radius m)

SAMPLE_BLOCK = 16_384
"""Samples evaluated between two deadline checks (a few milliseconds of work)."""


def _eval_planar(
    x0: float, y0: float, h0: float, pieces: list[_Piece], u: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Positions and headings at arc lengths `u` along a chain of arcs and straights."""
    starts = []
    x, y, h, acc = x0, y0, h0, 0.0
    for turn, length, radius in pieces:
        starts.append((acc, x, y, h))
        if turn == 0:
            x += length * math.cos(h)
            y += length * math.sin(h)
        else:
            h_new = h + turn * length / radius
            x += turn * radius * (math.sin(h_new) - math.sin(h))
            y -= turn * radius * (math.cos(h_new) - math.cos(h))
            h = h_new
        acc += length
    table = np.array(starts, dtype=np.float64)
    kappa = np.array([t / r if t else 0.0 for t, _, r in pieces], dtype=np.float64)
    idx = np.clip(np.searchsorted(table[:, 0], u, side="right") - 1, 0, len(pieces) - 1)
    du = u - table[idx, 0]
    xs, ys, hs, k = table[idx, 1], table[idx, 2], table[idx, 3], kappa[idx]
    hh = hs + k * du
    curved = k != 0.0
    safe_k = np.where(curved, k, 1.0)
    xx = np.where(curved, xs + (np.sin(hh) - np.sin(hs)) / safe_k, xs + du * np.cos(hs))
    yy = np.where(curved, ys - (np.cos(hh) - np.cos(hs)) / safe_k, ys + du * np.sin(hs))
    return xx, yy, hh


def _pieces(word: str, lengths_m: tuple[float, float, float], radius: float) -> list[_Piece]:
    return [(turn, length, radius) for turn, length in zip(_TURNS[word], lengths_m, strict=True)]


@dataclass(frozen=True)
class DubinsPath3D:
    """A 3D Dubins path: a horizontal Dubins path (optionally preceded by `loops` full turns of
    radius `loop_radius_m`, the high-altitude helix) and a CSC vertical profile over its length.

    `length_m` is the 3D arc length. Segment lengths are metres of horizontal arc for the
    horizontal word and metres of 3D arc for the vertical word.
    """

    start: Configuration
    goal: Configuration
    length_m: float
    horizontal_length_m: float
    horizontal_radius_m: float
    horizontal_word: str
    horizontal_segments_m: tuple[float, float, float]
    loops: int
    loop_radius_m: float
    vertical_radius_m: float
    vertical_word: str
    vertical_segments_m: tuple[float, float, float]

    def sample_states(self, step_m: float, *, deadline: float = math.inf) -> FloatArray:
        """(N, 5) array of x, y, z, heading, pitch at equal 3D arc-length spacing strictly below
        `step_m` (N >= 2); the first and last rows are exactly the start and goal.

        Sampled in blocks of `SAMPLE_BLOCK`, checking `deadline` (time.monotonic) before each:
        past it, `PlanningTimeoutError` (a long helix must not outlast the budget)."""
        if not step_m > 0.0:
            raise ValueError("step_m must be > 0")
        check_deadline(deadline, "sampling a Dubins path")
        n = math.floor(self.length_m / step_m) + 2
        t = np.linspace(0.0, self.length_m, n)
        out = np.empty((n, 5), dtype=np.float64)
        for first in range(0, n, SAMPLE_BLOCK):
            check_deadline(deadline, "sampling a Dubins path")
            block = slice(first, min(n, first + SAMPLE_BLOCK))
            out[block] = self._states_at(t[block])
        s0, g0 = self.start, self.goal
        out[0] = (s0.x, s0.y, s0.z, s0.heading_rad, s0.pitch_rad)
        out[-1] = (g0.x, g0.y, g0.z, g0.heading_rad, g0.pitch_rad)
        return out

    def _states_at(self, t: FloatArray) -> FloatArray:
        """x, y, z, heading, pitch at 3D arc lengths `t`."""
        s0 = self.start
        vpieces = _pieces(self.vertical_word, self.vertical_segments_m, self.vertical_radius_m)
        s, z, pitch = _eval_planar(0.0, s0.z, s0.pitch_rad, vpieces, t)
        hpieces: list[_Piece] = []
        if self.loops:
            first_turn = _TURNS[self.horizontal_word][0]
            hpieces.append(
                (first_turn, _TWO_PI * self.loops * self.loop_radius_m, self.loop_radius_m)
            )
        hpieces += _pieces(
            self.horizontal_word, self.horizontal_segments_m, self.horizontal_radius_m
        )
        x, y, heading = _eval_planar(
            s0.x, s0.y, s0.heading_rad, hpieces, np.clip(s, 0.0, self.horizontal_length_m)
        )
        out = np.empty((len(t), 5), dtype=np.float64)
        out[:, 0], out[:, 1], out[:, 2] = x, y, z
        out[:, 3] = (heading + math.pi) % _TWO_PI - math.pi
        out[:, 4] = pitch
        return out

    def sample(self, step_m: float, *, deadline: float = math.inf) -> FloatArray:
        """(N, 3) array of x, y, z; see `sample_states`."""
        return self.sample_states(step_m, deadline=deadline)[:, :3].copy()


def dubins_path_3d(
    start: Configuration,
    goal: Configuration,
    horizontal_radius_m: float,
    vertical_radius_m: float,
    max_climb_rad: float,
    max_descent_rad: float,
) -> DubinsPath3D | None:
    """Shortest path of Vana's decomposition from `start` to `goal` (see the module docstring for
    the constraints it guarantees).

    Returns None only when no path exists: the start or goal pitch lies outside
    [-max_descent_rad, max_climb_rad], or the altitude change needs a pitch limit that is zero.
    Raises ValueError for non-positive radii or pitch limits outside [0, pi/2).
    """
    sol = _solve(
        start, goal, horizontal_radius_m, vertical_radius_m, max_climb_rad, max_descent_rad
    )
    if sol is None:
        return None
    rv = vertical_radius_m
    return DubinsPath3D(
        start=start,
        goal=goal,
        length_m=sol.length,
        horizontal_length_m=sol.h_length,
        horizontal_radius_m=sol.h_radius,
        horizontal_word=sol.h_word,
        horizontal_segments_m=_segments_m(sol.h_word, sol.h_segs, sol.h_radius),
        loops=sol.loops,
        loop_radius_m=sol.loop_radius,
        vertical_radius_m=rv,
        vertical_word=sol.v_word,
        vertical_segments_m=(sol.v_segs[0] * rv, sol.v_segs[1], sol.v_segs[2] * rv),
    )


def dubins_length_3d(
    start: Configuration,
    goal: Configuration,
    horizontal_radius_m: float,
    vertical_radius_m: float,
    max_climb_rad: float,
    max_descent_rad: float,
) -> float:
    """3D length of `dubins_path_3d(...)` (math.inf when it would be None), without building
    the path object."""
    sol = _solve(
        start, goal, horizontal_radius_m, vertical_radius_m, max_climb_rad, max_descent_rad
    )
    return math.inf if sol is None else sol.length


def direction_angles(
    origin: tuple[float, float, float],
    target: tuple[float, float, float],
    max_climb_rad: float,
    max_descent_rad: float,
) -> tuple[float, float]:
    """Heading and flight-path angle of the direction from `origin` to `target` (seed paper
    eqs. 7-9: psi = atan2(dy, dx), gamma = asin(dz / |V|)), with gamma clamped to
    [-max_descent_rad, max_climb_rad] so the pose is always flyable. A purely vertical (or zero)
    vector has no heading: 0 is returned for it."""
    dx = target[0] - origin[0]
    dy = target[1] - origin[1]
    dz = target[2] - origin[2]
    norm = math.sqrt(dx * dx + dy * dy + dz * dz)
    heading = math.atan2(dy, dx) if dx != 0.0 or dy != 0.0 else 0.0
    gamma = math.asin(max(-1.0, min(1.0, dz / norm))) if norm > 0.0 else 0.0
    return heading, min(max(gamma, -max_descent_rad), max_climb_rad)
