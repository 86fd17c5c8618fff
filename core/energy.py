"""Energy along a 3D path: the seed paper's eq. 2 with its units corrected (../shared/NOTES.md).

Per sampled segment of 3D length ds and height change dz, with m the mass on board:

    E = m g ds / (theta eta) + m g max(dz, 0) / eta - recovery * m g max(-dz, 0) * eta   [J]

The first term is flight against drag at lift-to-drag ratio theta, the second the potential
energy bought when climbing, the third what a vehicle with `descent_recovery` > 0 gets back when
descending. This is the only energy formula in the project: estimates and real legs both use it.
"""

from __future__ import annotations

import numpy as np

from core.model import GRAVITY_MPS2, FloatArray, Vehicle

JOULES_PER_WH = 3600.0


def segment_energy_wh(
    horizontal_m: float | FloatArray,
    climb_m: float | FloatArray,
    vehicle: Vehicle,
    payload_kg: float,
) -> float | FloatArray:
    """Energy (Wh) of straight segments of horizontal length `horizontal_m` and height change
    `climb_m` (negative when descending). Works elementwise on arrays."""
    weight_n = vehicle.mass_kg(payload_kg) * GRAVITY_MPS2
    length_m = np.hypot(horizontal_m, climb_m)
    up_m = np.maximum(climb_m, 0.0)
    down_m = np.maximum(-np.asarray(climb_m, dtype=float), 0.0)
    joules = (
        weight_n * length_m / (vehicle.lift_to_drag * vehicle.efficiency)
        + weight_n * up_m / vehicle.efficiency
        - vehicle.descent_recovery * weight_n * down_m * vehicle.efficiency
    )
    return joules / JOULES_PER_WH


def path_energy_wh(samples: FloatArray, vehicle: Vehicle, payload_kg: float) -> float:
    """Energy (Wh) to fly the polyline through `samples` ((N, 3) x, y, z) with `payload_kg`."""
    points = np.asarray(samples, dtype=float)
    if len(points) < 2:
        return 0.0
    steps = np.diff(points, axis=0)
    horizontal = np.hypot(steps[:, 0], steps[:, 1])
    return float(np.sum(segment_energy_wh(horizontal, steps[:, 2], vehicle, payload_kg)))


def path_length_m(samples: FloatArray) -> float:
    """3D length (m) of the polyline through `samples`."""
    points = np.asarray(samples, dtype=float)
    if len(points) < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
