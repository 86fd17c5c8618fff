"""One leg: load the city version, project, plan off the event loop, render as GeoJSON."""

from __future__ import annotations

import math
import time
from typing import Any

from sqlalchemy.orm import Session

from app.common.geojson import ALTITUDE_REFERENCE
from app.errors import (
    ErrorItem,
    NonFiniteResult,
    PlanningFailed,
    PlanningTimeout,
    UnprocessableError,
)
from app.paths.geometry import line_string
from app.paths.schemas import PathRequest, leg_params
from app.planning import (
    FAILURE_CODES,
    check_payload,
    check_safety_distance,
    load_context,
    local_point,
    planning_slot,
    prepare_layer,
)
from app.resources import Resources
from core.leg_planner import plan_leg
from core.model import LegFailure, PlanningParams, PlanningTimeoutError


class PathService:
    def __init__(self, session: Session, resources: Resources, tenant_id: str) -> None:
        self.session = session
        self.resources = resources
        self.tenant_id = tenant_id

    def plan(self, request: PathRequest) -> dict[str, Any]:
        """The path as a GeoJSON Feature (a dict, rendered without re-validation: thousands
        of positions)."""
        metrics = self.resources.metrics
        try:
            feature = self._plan(request)
        except UnprocessableError as error:
            metrics.paths.labels(error.code).inc()
            raise
        metrics.paths.labels("ok").inc()
        return feature

    def _plan(self, request: PathRequest) -> dict[str, Any]:
        settings = self.resources.settings
        check_safety_distance(request.options.safety_distance_m, settings)
        context = load_context(self.session, self.resources, request, self.tenant_id)
        check_payload(request.payload_kg, context.vehicle)
        model = context.model
        start = local_point(model, request.start, settings.max_city_radius_m, "start")
        goal = local_point(model, request.goal, settings.max_city_radius_m, "goal")
        with planning_slot(self.resources):
            # The budget starts with the slot, once the version's index is ready: waiting for
            # either has its own bound (503 planner_busy / city_index_building).
            deadline = time.monotonic() + settings.planning_time_budget_s
            budget_s = prepare_layer(model, request.options.safety_distance_m, deadline)
            try:
                params = PlanningParams(**leg_params(request.options, budget_s))
            except ValueError as exc:
                raise UnprocessableError(str(exc)) from exc
            began = time.perf_counter()
            try:
                result = plan_leg(
                    start, goal, model.index, context.vehicle, params, request.payload_kg
                )
            except PlanningTimeoutError as exc:
                raise PlanningTimeout(str(exc)) from exc
            finally:
                self.resources.metrics.planning_duration.labels("path").observe(
                    time.perf_counter() - began
                )
        if isinstance(result, LegFailure):
            code = FAILURE_CODES[result.reason]
            raise PlanningFailed(
                code,
                result.message,
                [ErrorItem(id=result.building_id, reason=code, message=result.message)],
            )
        if not all(map(math.isfinite, (result.length_m, result.energy_wh, result.duration_s))):
            raise NonFiniteResult("the path's length, energy or duration is not a finite number")
        return {
            "type": "Feature",
            "altitude_reference": ALTITUDE_REFERENCE,
            "geometry": line_string(result.samples, model.projection),
            "properties": {
                "city_id": model.city_id,
                "city_version": model.version,
                "length_m": result.length_m,
                "energy_wh": result.energy_wh,
                "duration_s": result.duration_s,
                "payload_kg": request.payload_kg,
                "decisions": [
                    {"action": d.action, "building_id": d.building_id, "reason": d.reason}
                    for d in result.decisions
                ],
            },
        }
