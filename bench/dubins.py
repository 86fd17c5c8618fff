"""3D Dubins throughput on one core: `python -m bench.dubins [--n N] [--repeats R]`.

Prints paths per second (median over repeats) for the length only and for building the path and
sampling it at 1 m, over a seeded mix of level, climbing and steep configurations, and OMPL's
VanaStateSpace through its Python binding when available (same configurations with symmetric
pitch limits and a single radius; binding overhead included), with the ratio.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
import time
from collections.abc import Callable

from core.dubins import dubins_length_3d, dubins_path_3d
from core.model import Configuration

RADIUS_M = 10.0
PITCH_RAD = math.radians(30.0)


def configurations(n: int) -> list[tuple[Configuration, Configuration]]:
    """A third each: level legs, gentle climbs/descents, and steep ones (close, large dz)."""
    rng = random.Random(0)
    out = []
    for i in range(n):
        kind = i % 3
        a = Configuration(
            rng.uniform(0, 500),
            rng.uniform(0, 500),
            rng.uniform(0, 100),
            rng.uniform(-math.pi, math.pi),
            0.0 if kind == 0 else rng.uniform(-PITCH_RAD, PITCH_RAD),
        )
        if kind == 2:
            bx, by = a.x + rng.uniform(-50, 50), a.y + rng.uniform(-50, 50)
            dz = rng.uniform(-150, 150)
        else:
            bx, by = rng.uniform(0, 500), rng.uniform(0, 500)
            dz = 0.0 if kind == 0 else rng.uniform(-30, 30)
        b = Configuration(
            bx,
            by,
            a.z + dz,
            rng.uniform(-math.pi, math.pi),
            0.0 if kind == 0 else rng.uniform(-PITCH_RAD, PITCH_RAD),
        )
        out.append((a, b))
    return out


def rate(fn: Callable[[], None], n: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--n", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    pairs = configurations(args.n)

    def lengths() -> None:
        for a, b in pairs:
            dubins_length_3d(a, b, RADIUS_M, RADIUS_M, PITCH_RAD, PITCH_RAD)

    def sampled() -> None:
        for a, b in pairs:
            path = dubins_path_3d(a, b, RADIUS_M, RADIUS_M, PITCH_RAD, PITCH_RAD)
            assert path is not None
            path.sample(1.0)

    ours = rate(lengths, args.n, args.repeats)
    print(f"configurations: {args.n} (level/climb/steep thirds), repeats: {args.repeats}")
    print(f"core.dubins length only      : {ours:10.0f} paths/s (target >= 10000)")
    print(f"core.dubins path + 1 m sample: {rate(sampled, args.n, args.repeats):10.0f} paths/s")
    try:
        from ompl import base as ob
    except ImportError:
        print("OMPL not available: skipped")
        return
    space = ob.VanaStateSpace(RADIUS_M, PITCH_RAD)

    def state(c: Configuration):  # type: ignore[no-untyped-def]
        s = space.allocState()
        s[0], s[1], s[2] = c.x, c.y, c.z
        s.setYaw(c.heading_rad)
        s.setPitch(c.pitch_rad)
        return s

    states = [(state(a), state(b)) for a, b in pairs]

    def ompl_lengths() -> None:
        for s, g in states:
            space.distance(s, g)

    theirs = rate(ompl_lengths, args.n, args.repeats)
    print(f"OMPL VanaStateSpace distance : {theirs:10.0f} paths/s (via Python binding)")
    print(f"ratio core.dubins / OMPL     : {ours / theirs:10.2f}")


if __name__ == "__main__":
    main()
