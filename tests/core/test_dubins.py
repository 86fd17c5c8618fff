"""Tests of core.dubins: planar words against hand-computed lengths, forward integration and
OMPL; 3D paths against OMPL's VanaStateSpace and against the constraints, measured on samples."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.dubins import (
    WORDS,
    DubinsPath3D,
    direction_angles,
    dubins_length_3d,
    dubins_path_3d,
    dubins_shortest,
    dubins_word_length,
    dubins_word_segments,
    vertical_dubins_length,
)
from core.model import Configuration

PI = math.pi
SETTINGS = settings(max_examples=150, derandomize=True, deadline=None)


def _integrate(
    start: tuple[float, float, float], word: str, lengths: tuple[float, ...], r: float
) -> tuple[float, float, float]:
    """Fly the segments with small Euler-free steps (exact arcs), independently of the solver."""
    x, y, h = start
    for kind, length in zip(word, lengths, strict=True):
        if kind == "S":
            x, y = x + length * math.cos(h), y + length * math.sin(h)
            continue
        turn = 1.0 if kind == "L" else -1.0
        # centre of the turning circle, then rotate the position about it
        cx, cy = x - turn * r * math.sin(h), y + turn * r * math.cos(h)
        dh = turn * length / r
        ox, oy = x - cx, y - cy
        x = cx + ox * math.cos(dh) - oy * math.sin(dh)
        y = cy + ox * math.sin(dh) + oy * math.cos(dh)
        h += dh
    return x, y, h


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + PI) % (2 * PI) - PI)


# --- planar --------------------------------------------------------------------------------------

HAND_CASES = [
    # straight line: every CSC word degenerates to it
    ((0, 0, 0), (10, 0, 0), 1.0, {"LSL": 10, "RSR": 10, "LSR": 10, "RSL": 10}),
    # U-turn onto the start's left circle: half a left circle; RSR loops round the right circles
    ((0, 0, 0), (0, 2, PI), 1.0, {"LSL": PI, "RSR": 3 * PI + 4}),
    # quarter turn on the left circle; RSR: two 7/4 turns joined by 2 sqrt 2
    (
        (0, 0, 0),
        (1, 1, PI / 2),
        1.0,
        {"LSL": PI / 2, "LSR": PI / 2, "RSL": PI / 2, "RSR": 7 * PI / 2 + 2 * math.sqrt(2)},
    ),
    # end circles 2r apart: the middle circle makes an equilateral triangle with them,
    # arcs pi/6 + pi/3 + pi/6 (the other middle circle gives 10 pi / 3)
    ((0, 0, 0), (2, 0, 0), 1.0, {"LRL": 2 * PI / 3, "RLR": 2 * PI / 3}),
    # scaled by the radius
    ((0, 0, 0), (0, 20, PI), 10.0, {"LSL": 10 * PI}),
    # LSR/RSL impossible when the circles overlap; CCC impossible beyond 4r
    ((0, 0, 0), (0.5, 0, PI), 1.0, {"RSL": None}),
    ((0, 0, 0), (50, 0, 0), 1.0, {"LRL": None, "RLR": None}),
]


@pytest.mark.parametrize(("start", "goal", "r", "expected"), HAND_CASES)
def test_planar_hand_cases(start, goal, r, expected) -> None:
    for word, length in expected.items():
        got = dubins_word_length(word, start, goal, r)
        if length is None:
            assert got is None, word
        else:
            assert got == pytest.approx(length, abs=1e-9), word


def test_planar_shortest_hand_cases() -> None:
    assert dubins_shortest((0, 0, 0), (10, 0, 0), 1.0)[0] == pytest.approx(10)
    length, word, segs = dubins_shortest((0, 0, 0), (0, 2, PI), 1.0)
    assert length == pytest.approx(PI)
    assert sum(segs) == pytest.approx(PI)
    # the LRL case: the straight line is shorter than 2 pi / 3
    assert dubins_shortest((0, 0, 0), (2, 0, 0), 1.0)[0] == pytest.approx(2)
    # turning round on the spot: the end circles are 2r apart, the middle one makes an
    # equilateral triangle with them, arcs pi/3 + 5 pi/3 + pi/3 (a CCC word is optimal)
    length, word, _ = dubins_shortest((0, 0, 0), (0, 0, PI), 1.0)
    assert word in ("LRL", "RLR")
    assert length == pytest.approx(7 * PI / 3)


pose = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-PI, PI))
turn = st.floats(0.0, 2 * PI - 1e-3)


@SETTINGS
@given(
    start=pose,
    word=st.sampled_from(WORDS),
    a=turn,
    b=st.floats(0.0, 30.0),
    c=turn,
    r=st.floats(0.5, 5.0),
)
def test_planar_words_by_forward_integration(start, word, a, b, c, r) -> None:
    """Fly a random path of the word; the word's solver must find one at most as long (equal
    for CSC, which is unique given its turn directions), whose segments reach the goal."""
    middle = b if word[1] == "S" else min(b / 30.0, 1.0) * (2 * PI - 1e-3) * r
    if word[1] != "S":
        middle = max(middle, PI * r)  # only CCC paths with a middle arc over pi are unique
    built = (a * r, middle, c * r)
    goal = _integrate(start, word, built, r)
    got = dubins_word_length(word, start, goal, r)
    assert got is not None
    assert got <= sum(built) + 1e-7
    if word[1] == "S" and a > 1e-6 and c > 1e-6:
        assert got == pytest.approx(sum(built), abs=1e-7)
    segs = dubins_word_segments(word, start, goal, r)
    assert segs is not None and sum(segs) == pytest.approx(got)
    end = _integrate(start, word, segs, r)
    assert end[:2] == pytest.approx(goal[:2], abs=1e-6 * r)  # _ANGLE_EPS snapping
    assert _angle_diff(end[2], goal[2]) < 1e-6


@SETTINGS
@given(start=pose, goal=pose, r=st.floats(0.5, 5.0))
def test_planar_shortest_is_min_of_words(start, goal, r) -> None:
    length, word, segs = dubins_shortest(start, goal, r)
    lengths = [dubins_word_length(w, start, goal, r) for w in WORDS]
    assert length == pytest.approx(min(x for x in lengths if x is not None), abs=1e-6 * r)
    end = _integrate(start, word, segs, r)
    assert end[:2] == pytest.approx(goal[:2], abs=1e-6 * r)  # _ANGLE_EPS snapping
    assert _angle_diff(end[2], goal[2]) < 1e-6
    assert length >= math.dist(start[:2], goal[:2]) - 1e-6 * r


def test_planar_shortest_matches_ompl() -> None:
    ob = pytest.importorskip("ompl.base")
    rng = random.Random(7)
    for _ in range(2000):
        r = rng.uniform(0.5, 5.0)
        a = (rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-PI, PI))
        b = (rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-PI, PI))
        space = ob.DubinsStateSpace(r)
        s, g = space.allocState(), space.allocState()
        s.setXY(a[0], a[1])
        s.setYaw(a[2])
        g.setXY(b[0], b[1])
        g.setYaw(b[2])
        assert dubins_shortest(a, b, r)[0] == pytest.approx(
            space.distance(s, g), rel=1e-9, abs=1e-9
        )


# --- 3D against OMPL -----------------------------------------------------------------------------


def _ompl_vana(rho: float, pitch: float):  # type: ignore[no-untyped-def]
    ob = pytest.importorskip("ompl.base")
    space = ob.VanaStateSpace(rho, pitch)

    def state(c: Configuration):  # type: ignore[no-untyped-def]
        s = space.allocState()
        s[0], s[1], s[2] = c.x, c.y, c.z
        s.setYaw(c.heading_rad)
        s.setPitch(c.pitch_rad)
        return s

    return space, state


def _ompl_style(
    a: Configuration, b: Configuration, rho: float, pitch: float, tol: float
) -> float | None:
    """OMPL's VanaStateSpace rebuilt from this module's parts: coupled radii
    1/r_h^2 + 1/r_v^2 = 1/rho^2, only the shortest vertical word is tried, the radius starts at
    2 rho and doubles, then a local step search refines it."""

    def decoupled(rh: float) -> float | None:
        inv = 1 / rho**2 - 1 / rh**2
        if inv <= 0:
            return None
        rv = 1 / math.sqrt(inv)
        lh = dubins_shortest((a.x, a.y, a.heading_rad), (b.x, b.y, b.heading_rad), rh)[0]
        lv, word, segs = dubins_shortest((0.0, a.z, a.pitch_rad), (lh, b.z, b.pitch_rad), rv)
        if word[1] != "S":
            return None
        p = a.pitch_rad
        for kind, seg in ((word[0], segs[0]), (word[2], segs[2])):
            p += seg / rv if kind == "L" else -seg / rv
            if not -pitch <= p <= pitch:
                return None
        return lv

    mult = 2.0
    best = decoupled(rho * mult)
    for _ in range(32):
        if best is not None:
            break
        mult *= 2
        best = decoupled(rho * mult)
    if best is None:
        return None
    step = 0.1
    while abs(step) > tol:
        m2 = max(1.0, mult + step)
        l2 = decoupled(rho * m2)
        if l2 is not None and l2 < best:
            mult, best = m2, l2
            step *= 2
        else:
            step *= -0.1
    return best


def _random_configs(rng: random.Random, lo: float, hi: float) -> tuple[Configuration, ...]:
    return tuple(
        Configuration(
            rng.uniform(-100, 100),
            rng.uniform(-100, 100),
            rng.uniform(0, 100),
            rng.uniform(-PI, PI),
            rng.uniform(-lo, hi),
        )
        for _ in range(2)
    )


def test_3d_ompl_difference_explained() -> None:
    """OMPL's Vana length differs from ours; rebuilding OMPL's algorithm from our planar and
    vertical parts reproduces it, so the parts agree and the difference is the algorithm:
    OMPL couples the radii (total 3D curvature <= 1/rho) and searches the radius locally.
    Every OMPL path satisfies our constraints with R_h = R_v = rho, so ours is never longer."""
    rho, pitch = 10.0, math.radians(30)
    space, state = _ompl_vana(rho, pitch)
    rng = random.Random(11)
    for _ in range(300):
        a, b = _random_configs(rng, pitch, pitch)
        path = space.getPath(state(a), state(b))
        replica = _ompl_style(a, b, rho, pitch, space.getTolerance())
        assert (path is None) == (replica is None)
        if path is None:
            continue
        assert replica == pytest.approx(path.length(), rel=1e-6)
        ours = dubins_length_3d(a, b, rho, rho, pitch, pitch)
        assert ours <= path.length() * (1 + 1e-9)


def test_3d_level_matches_ompl_vana_and_planar() -> None:
    """Level legs: the vertical problem is a straight line, so every method gives the planar
    Dubins length."""
    rho, pitch = 10.0, math.radians(30)
    space, state = _ompl_vana(rho, pitch)
    rng = random.Random(5)
    for _ in range(200):
        a = Configuration(
            rng.uniform(-100, 100), rng.uniform(-100, 100), 50.0, rng.uniform(-PI, PI), 0.0
        )
        b = Configuration(
            rng.uniform(-100, 100), rng.uniform(-100, 100), 50.0, rng.uniform(-PI, PI), 0.0
        )
        planar = dubins_shortest((a.x, a.y, a.heading_rad), (b.x, b.y, b.heading_rad), rho)[0]
        assert dubins_length_3d(a, b, rho, rho, pitch, pitch) == pytest.approx(planar)
        # OMPL's horizontal radius is at least 2 rho: compare with the planar length there
        path = space.getPath(state(a), state(b))
        planar_ompl = dubins_shortest(
            (a.x, a.y, a.heading_rad), (b.x, b.y, b.heading_rad), path.horizontalRadius_
        )[0]
        assert path.length() == pytest.approx(planar_ompl, rel=1e-6)


# --- 3D properties -------------------------------------------------------------------------------


def _menger(p: np.ndarray) -> np.ndarray:
    """Curvature of the circle through each three consecutive points."""
    a = np.linalg.norm(p[1:-1] - p[:-2], axis=1)
    b = np.linalg.norm(p[2:] - p[1:-1], axis=1)
    c = np.linalg.norm(p[2:] - p[:-2], axis=1)
    u, v = p[1:-1] - p[:-2], p[2:] - p[:-2]
    area2 = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    ok = (a > 1e-6) & (b > 1e-6) & (c > 1e-6)
    return np.where(ok, 2 * area2 / np.where(ok, a * b * c, 1.0), 0.0)


def check_path(
    path: DubinsPath3D,
    start: Configuration,
    goal: Configuration,
    rh: float,
    rv: float,
    climb: float,
    descent: float,
    step: float,
) -> None:
    states = path.sample_states(step)
    xyz = states[:, :3]
    # exact ends
    assert tuple(states[0]) == (start.x, start.y, start.z, start.heading_rad, start.pitch_rad)
    assert tuple(states[-1]) == (goal.x, goal.y, goal.z, goal.heading_rad, goal.pitch_rad)
    assert np.array_equal(path.sample(step), xyz)
    # the path really reaches the goal: the last computed sample is one step from it
    d = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    assert d.max() <= step * (1 + 1e-9) + 1e-6  # goal snapped within 1e-6 m
    # chords are shorter than the arc by about (step kappa)^2 / 24
    kappa = math.hypot(1 / rh, 1 / rv)
    assert d.sum() == pytest.approx(path.length_m, rel=(step * kappa) ** 2 / 20 + 1e-6, abs=1e-6)
    assert path.length_m >= math.dist((start.x, start.y, start.z), (goal.x, goal.y, goal.z)) - 1e-6
    # pitch limits, from the states and from the chords
    assert states[:, 4].min() >= -descent - 1e-9
    assert states[:, 4].max() <= climb + 1e-9
    dh = np.hypot(np.diff(xyz[:, 0]), np.diff(xyz[:, 1]))
    chord_pitch = np.arctan2(np.diff(xyz[:, 2]), dh)
    # a chord of a horizontal arc is shorter than the arc, so it looks a little steeper
    x = step / (2 * rh)
    shrink = math.sin(x) / x
    assert chord_pitch.min() >= -math.atan(math.tan(descent) / shrink) - 1e-6
    assert chord_pitch.max() <= math.atan(math.tan(climb) / shrink) + 1e-6
    # vertical curvature: pitch change per metre of 3D arc
    spacing = path.length_m / (len(states) - 1)
    if len(states) > 2:
        assert np.abs(np.diff(states[:, 4])).max() / spacing <= (1 + 1e-6) / rv
        # Chords of a path that turns and climbs at once read their pitch a little steep
        # (the horizontal chord is shorter than the arc): the verifier allows 5 %.
        assert np.abs(np.diff(chord_pitch)).max() / spacing <= 1.05 / rv + 1e-9
        # horizontal curvature of the xy projection, measured on the positions only
        assert _menger(xyz[:, :2]).max() <= (1 + 1e-3) / rh
        # reported headings follow the chords
        mid_heading = np.arctan2(np.diff(xyz[:, 1]), np.diff(xyz[:, 0]))
        err = np.abs((mid_heading - states[:-1, 3] + PI) % (2 * PI) - PI)
        assert err.max() <= 1.01 * spacing / rh + 1e-6


@st.composite
def problems(draw, symmetric: bool = False):  # type: ignore[no-untyped-def]
    rh = draw(st.floats(5.0, 30.0))
    rv = draw(st.floats(5.0, 30.0))
    climb = draw(st.floats(math.radians(5), math.radians(45)))
    descent = climb if symmetric else draw(st.floats(math.radians(5), math.radians(45)))
    kind = draw(st.sampled_from(["level", "climb", "steep", "near"]))
    span = 30.0 if kind == "near" else 300.0
    dz_max = {"level": 0.0, "climb": 30.0, "steep": 200.0, "near": 60.0}[kind]

    def config(z: float) -> Configuration:
        pitch = 0.0 if kind == "level" else draw(st.floats(-descent, climb))
        return Configuration(
            draw(st.floats(-span, span)),
            draw(st.floats(-span, span)),
            z,
            draw(st.floats(-PI, PI)),
            pitch,
        )

    a = config(draw(st.floats(0.0, 100.0)))
    b = config(a.z + draw(st.floats(-dz_max, dz_max)))
    return a, b, rh, rv, climb, descent


@SETTINGS
@given(problems(), st.sampled_from([0.5, 1.0, 2.0]))
def test_3d_samples_respect_constraints(problem, step) -> None:
    a, b, rh, rv, climb, descent = problem
    path = dubins_path_3d(a, b, rh, rv, climb, descent)
    assert path is not None
    assert dubins_length_3d(a, b, rh, rv, climb, descent) == path.length_m
    check_path(path, a, b, rh, rv, climb, descent, step)


def test_3d_straight_climb_is_a_line() -> None:
    pitch = math.atan2(30.0, 100.0)
    a = Configuration(0, 0, 0, 0.3, pitch)
    b = Configuration(100 * math.cos(0.3), 100 * math.sin(0.3), 30, 0.3, pitch)
    assert dubins_length_3d(a, b, 10, 10, 0.5, 0.5) == pytest.approx(math.hypot(100, 30))


def test_3d_steep_climb_straight_ahead_uses_a_helix() -> None:
    """Goal straight ahead and far above: no radius lengthens the straight horizontal path
    (OMPL gives up here), so full turns are added; all constraints still hold."""
    climb = math.radians(30)
    a = Configuration(0, 0, 0, 0, 0)
    b = Configuration(10, 0, 100, 0, 0)
    path = dubins_path_3d(a, b, 10, 10, climb, climb)
    assert path is not None and path.loops >= 1
    check_path(path, a, b, 10, 10, climb, climb, 1.0)
    # the straight part flies at the climb limit: 100 m at 30 degrees, plus the two arcs
    assert path.length_m == pytest.approx(100 / math.sin(climb), rel=0.05)


def test_3d_small_deficit_grows_the_radius() -> None:
    """A climb a little too steep for the shortest horizontal path: Vana's radius increase."""
    a = Configuration(0, 0, 0, 0, 0)
    b = Configuration(0, 20, 20, PI, 0)
    path = dubins_path_3d(a, b, 10, 10, math.radians(30), math.radians(30))
    assert path is not None
    assert path.horizontal_radius_m > 10 and path.loops == 0
    check_path(path, a, b, 10, 10, math.radians(30), math.radians(30), 1.0)


def test_3d_asymmetric_pitch_limits() -> None:
    a = Configuration(0, 0, 100, 0, 0)
    b = Configuration(200, 0, 0, 0, 0)
    slow_descent = dubins_path_3d(a, b, 10, 10, math.radians(30), math.radians(10))
    fast_descent = dubins_path_3d(a, b, 10, 10, math.radians(10), math.radians(30))
    assert slow_descent is not None and fast_descent is not None
    assert slow_descent.length_m > fast_descent.length_m
    assert slow_descent.sample_states(1.0)[:, 4].min() >= -math.radians(10) - 1e-9


def _reverse(c: Configuration) -> Configuration:
    return Configuration(c.x, c.y, c.z, c.heading_rad + PI, -c.pitch_rad)


def test_3d_distance_is_not_symmetric_but_reversible() -> None:
    """Not a metric: d(a, b) != d(b, a) in general (a turn at the start is not a turn at the
    end). Flying the same curve backwards gives d(a, b) = d(rev b, rev a) for symmetric
    pitch limits."""
    rng = random.Random(3)
    pitch = math.radians(25)
    asymmetric = 0
    for _ in range(200):
        a, b = _random_configs(rng, pitch, pitch)
        forward = dubins_length_3d(a, b, 10, 12, pitch, pitch)
        backward = dubins_length_3d(b, a, 10, 12, pitch, pitch)
        asymmetric += abs(forward - backward) > 1e-6 * forward
        reversed_ = dubins_length_3d(_reverse(b), _reverse(a), 10, 12, pitch, pitch)
        assert reversed_ == pytest.approx(forward, rel=1e-6)
    assert asymmetric > 100
    if (ob := _maybe_ompl()) is not None:
        assert not ob.VanaStateSpace(10.0, pitch).isMetricSpace()


def _maybe_ompl():  # type: ignore[no-untyped-def]
    try:
        import ompl.base as ob
    except ImportError:
        return None
    return ob


def test_3d_none_when_no_path() -> None:
    climb = math.radians(20)
    a = Configuration(0, 0, 0, 0, math.radians(25))
    b = Configuration(100, 0, 0, 0, 0)
    assert dubins_path_3d(a, b, 10, 10, climb, climb) is None
    assert dubins_length_3d(a, b, 10, 10, climb, climb) == math.inf
    assert dubins_path_3d(b, a, 10, 10, climb, climb) is None  # goal pitch outside too
    # level-only vehicle cannot change altitude
    assert dubins_path_3d(b, Configuration(200, 0, 10, 0, 0), 10, 10, 0.0, 0.0) is None
    with pytest.raises(ValueError):
        dubins_path_3d(a, b, 0.0, 10, climb, climb)


def test_3d_same_pose_has_zero_length() -> None:
    a = Configuration(1, 2, 3, 0.4, 0.1)
    path = dubins_path_3d(a, a, 10, 10, 0.5, 0.5)
    assert path is not None and path.length_m == pytest.approx(0.0, abs=1e-9)
    assert path.sample(1.0).shape == (2, 3)


def test_vertical_length_parts() -> None:
    assert vertical_dubins_length(100, 0, 0, 0, 10, 0.5, 0.5) == pytest.approx(100)
    assert vertical_dubins_length(10, 100, 0, 0, 10, 0.5, 0.5) == math.inf


def test_direction_angles() -> None:
    c, d = math.radians(30), math.radians(20)
    assert direction_angles((0, 0, 0), (10, 10, 0), c, d) == pytest.approx((PI / 4, 0.0))
    h, g = direction_angles((0, 0, 0), (-10, 0, 10), c, d)
    assert h == pytest.approx(PI) and g == pytest.approx(c)  # 45 degrees clamped to 30
    h, g = direction_angles((0, 0, 0), (3, 4, 5 * math.tan(math.radians(10))), c, d)
    assert h == pytest.approx(math.atan2(4, 3)) and g == pytest.approx(math.radians(10))
    assert direction_angles((0, 0, 10), (0, 0, 0), c, d) == (0.0, -d)
    assert direction_angles((1, 1, 1), (1, 1, 1), c, d) == (0.0, 0.0)
