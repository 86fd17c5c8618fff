"""The sequencing estimate of a drone leg, from the one energy formula (core/energy.py).

Straight-line flight at cruise altitude plus the vertical take-off to it and the landing from
it, as the seed paper's Section 4.2.1 prescribes, times a margin (the paper's "threshold") for
the detours real legs fly around buildings. Eq. 2 is linear in the mass on board, so the
estimate splits exactly into a part for the empty vehicle and a part per kilogram of payload,
which is the form the engine takes (problem.py).
"""

from __future__ import annotations

import numpy as np

from core.energy import segment_energy_wh
from core.model import FloatArray, PlanningParams, Vehicle

ESTIMATE_MARGIN = 1.1
"""Real legs around buildings are longer than the straight line; 10 % keeps most estimated
routes feasible on the real legs, and the repair step (plan.py) handles the rest."""


def estimate_matrices(
    xy: FloatArray, vehicle: Vehicle, params: PlanningParams
) -> tuple[FloatArray, FloatArray]:
    """(energy with no payload, energy per kg of payload), Wh, between every pair of points."""
    horizontal = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    cruise = params.cruise_altitude_m

    def at(payload_kg: float) -> FloatArray:
        flight = np.asarray(segment_energy_wh(horizontal, 0.0, vehicle, payload_kg))
        up_down = float(segment_energy_wh(0.0, cruise, vehicle, payload_kg)) + float(
            segment_energy_wh(0.0, -cruise, vehicle, payload_kg)
        )
        energy = ESTIMATE_MARGIN * (flight + up_down)
        np.fill_diagonal(energy, 0.0)
        return energy

    empty = at(0.0)
    return empty, at(1.0) - empty


def lower_bound_matrices(xy: FloatArray, vehicle: Vehicle) -> tuple[FloatArray, FloatArray]:
    """(energy with no payload, energy per kg of payload), Wh, that no real leg between two
    ground points undercuts: level flight along the straight line between them. A real leg is
    at least that long, and whatever it climbs it descends again, recovering at most part of
    the energy the climb cost (eq. 2: recovery * eta <= 1 / eta). So a route that breaks the
    battery limit on these arcs breaks it on every real leg too; the drone layer uses them to
    decide that a customer is unreachable only once the real legs say so."""
    horizontal = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))

    def at(payload_kg: float) -> FloatArray:
        return np.asarray(segment_energy_wh(horizontal, 0.0, vehicle, payload_kg))

    empty = at(0.0)
    return empty, at(1.0) - empty
