"""Dubins-RRT* and RRTConnect from OMPL (PyPI `ompl` 2.0.x, nanobind Python bindings).

The state space is OMPL's `VanaStateSpace` (Vana et al.'s 3D Dubins airplane: position, yaw and
pitch; one turning radius for both planes; symmetric pitch limit). What the binding offers, as
found by experiment on ompl 2.0.1:
- `VanaStateSpace(turningRadius, maxPitch)` or `(turningRadius, (minPitch, maxPitch))`;
  `setBounds(RealVectorBounds(3))` bounds x, y, z. States are `VanaStateType`: `s[0..2]` are
  x, y, z, yaw and pitch go through `getYaw/setYaw/getPitch/setPitch`.
- `SimpleSetup.setStateValidityChecker` takes a plain Python callable `State -> bool`, so our
  envelope check is the validity checker; motions are checked by OMPL's discrete motion
  validator at `SpaceInformation.setStateValidityCheckingResolution` (a fraction of the space's
  extent). The Python callback is the bottleneck: a few thousand checks per second is the
  price of a Python checker.
- OMPL warns that RRT* "requires a state space with symmetric distance and symmetric
  interpolation"; Vana's distance is not symmetric. It runs anyway, as in the paper's
  Dubins-RRT*; its optimality guarantee does not hold on this space.
- Interpreter exit prints nanobind "leaked instance" lines for OMPL objects: harmless noise.

The solution path is interpolated by OMPL itself (Vana curves), so it is flyable as it stands;
its samples are then checked against the envelopes and by the common verifier like every other
planner's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bench.baselines.common import climb_slope, flight_checker
from core.airspace.checker import OVER_TOP_M, AirspaceChecker, Margins, hard_margin_m
from core.airspace.obstacles import ObstacleIndex
from core.model import FloatArray, PlanningParams, Vehicle

CHECK_SPACING_M = 2.0
"""Distance between OMPL's motion-validation checks; the validity checker's margin is raised
by half of it so the unchecked stretch between two checks still clears the hard margin."""

RADIUS_FACTOR = 1.1
"""OMPL gets this multiple of the turning radius. With the vehicle's own 10 m, resampled Vana
paths still read up to 0.107 /m of vertical curvature at 1 m sampling against the verifier's
0.105 (1/R + 5 %), on some instances. 10 % more radius covers that sampling error; it only
makes RRT*'s task harder, never easier."""

MAP_PAD_M = 100.0
"""The sampling box extends this far beyond the start and goal (the map's margins)."""

try:  # pragma: no cover - depends on the machine
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    HAVE_OMPL = True
except ImportError:  # pragma: no cover
    HAVE_OMPL = False


def _plan(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
    planner: str,
) -> FloatArray | None:
    if not HAVE_OMPL:
        return None
    layer = index.layer(params.safety_distance_m)
    hard = hard_margin_m(params.sample_step_m)
    grow = hard + 0.5 * CHECK_SPACING_M
    top = hard + OVER_TOP_M + 0.5 * CHECK_SPACING_M
    checker = AirspaceChecker(layer, Margins(grow, grow, top), params.max_altitude_m)
    pitch = min(vehicle.max_climb_rad, vehicle.max_descent_rad)  # Vana: symmetric only
    space = ob.VanaStateSpace(
        RADIUS_FACTOR * max(vehicle.min_turn_radius_m, vehicle.min_vertical_radius_m), pitch
    )
    bounds = ob.RealVectorBounds(3)
    lo_x = min(start[0], goal[0]) - MAP_PAD_M
    hi_x = max(start[0], goal[0]) + MAP_PAD_M
    lo_y = min(start[1], goal[1]) - MAP_PAD_M
    hi_y = max(start[1], goal[1]) + MAP_PAD_M
    for axis, (lo, hi) in enumerate(((lo_x, hi_x), (lo_y, hi_y), (0.0, params.max_altitude_m))):
        bounds.setLow(axis, float(lo))
        bounds.setHigh(axis, float(hi))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    sx, sy, gx, gy = float(start[0]), float(start[1]), float(goal[0]), float(goal[1])
    slope = climb_slope(vehicle)
    cruise = params.cruise_altitude_m

    def valid(state: object) -> bool:
        x, y, z = state[0], state[1], state[2]  # type: ignore[index]
        # The cruise band (see bench.baselines.common), reached on the climb-out slope.
        floor = (
            min(cruise, slope * math.hypot(x - sx, y - sy), slope * math.hypot(x - gx, y - gy))
            - 1.0
        )
        if z < floor or z > params.max_altitude_m - hard:
            return False
        return checker.point_clear((x, y, z))

    setup.setStateValidityChecker(valid)
    heading = math.atan2(gy - sy, gx - sx)
    ends = []
    for point, sign in ((start, 1.0), (goal, -1.0)):
        state = space.allocState()
        state[0], state[1], state[2] = float(point[0]), float(point[1]), float(point[2])
        state.setYaw(heading)
        state.setPitch(sign * math.atan(slope) if point[2] < cruise else 0.0)
        ends.append(state)
    setup.setStartAndGoalStates(ends[0], ends[1])
    info = setup.getSpaceInformation()
    extent = space.getMaximumExtent()
    info.setStateValidityCheckingResolution(min(0.5, CHECK_SPACING_M / extent))
    if planner == "rrtstar":
        setup.setPlanner(og.RRTstar(info))
        setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    else:
        setup.setPlanner(og.RRTConnect(info))
    status = setup.solve(float(budget_s))
    if not status or not setup.haveExactSolutionPath():
        return None
    path = setup.getSolutionPath()
    path.interpolate(max(2, math.ceil(4 * path.length() / params.sample_step_m)))
    dense = np.array([(s[0], s[1], s[2]) for s in path.getStates()], dtype=float)
    samples = _resample(dense, 0.9 * params.sample_step_m)
    return samples if flight_checker(layer, params).samples_clear(samples) else None


def _resample(points: FloatArray, step_m: float) -> FloatArray:
    """Equal arc-length samples of a dense polyline. OMPL's `interpolate` spreads states per
    motion, leaving near-duplicate states where motions join; a step of millimetres with a
    rounding-level pitch change reads as a huge curvature to any sampled-curvature check."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    along = np.concatenate(([0.0], np.cumsum(steps)))
    count = max(2, math.ceil(along[-1] / step_m) + 1)
    t = np.linspace(0.0, along[-1], count)
    return np.column_stack([np.interp(t, along, points[:, k]) for k in range(3)])


def rrtstar(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """OMPL RRT* on the Vana space, path-length objective, for the whole budget."""
    return _plan(start, goal, index, vehicle, params, budget_s, "rrtstar")


def rrtconnect(
    start: Sequence[float],
    goal: Sequence[float],
    index: ObstacleIndex,
    vehicle: Vehicle,
    params: PlanningParams,
    budget_s: float,
) -> FloatArray | None:
    """OMPL RRTConnect on the Vana space: the first path found, not simplified."""
    return _plan(start, goal, index, vehicle, params, budget_s, "rrtconnect")
