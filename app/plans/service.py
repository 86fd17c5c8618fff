"""Delivery jobs: validate, load the city version and stations, plan off the event loop within
the time budget, store the answer, and read it back unchanged."""

from __future__ import annotations

import json
import time
from typing import Any

from sqlalchemy.orm import Session

from app.charging_stations.repository import StationRepository
from app.errors import (
    DepotInSafetyZone,
    DuplicateDeliveryId,
    ErrorItem,
    PlanningTimeout,
    PlanNotFound,
    ProblemError,
    TooManyDeliveries,
    UnprocessableError,
)
from app.paths.schemas import leg_params
from app.planning import PlanningContext, load_context, local_point
from app.plans import render
from app.plans.models import PlanRecord
from app.plans.repository import PlanRepository
from app.plans.schemas import PlanRequest
from app.resources import Resources
from core.leg_planner import VERIFY_SLACK_M
from core.model import PlanningParams, PlanningTimeoutError
from core.routing import plan_deliveries
from core.routing.types import ChargingStation, Customer, DeliveryJob, RoutingOptions


class PlanService:
    def __init__(self, session: Session, resources: Resources) -> None:
        self.session = session
        self.resources = resources
        self.plans = PlanRepository(session)

    def create(self, request: PlanRequest) -> dict[str, Any]:
        metrics = self.resources.metrics
        try:
            document = self._create(request)
        except ProblemError as error:
            metrics.plans.labels(error.code).inc()
            raise
        metrics.plans.labels(document["status"]).inc()
        return document

    def _create(self, request: PlanRequest) -> dict[str, Any]:
        settings = self.resources.settings
        if len(request.deliveries) > settings.max_deliveries_per_plan:
            raise TooManyDeliveries(
                f"{len(request.deliveries)} deliveries; at most "
                f"{settings.max_deliveries_per_plan} per plan"
            )
        _check_unique_ids(request)
        stations = (
            StationRepository(self.session).all(request.city_id)
            if request.options.use_charging_stations
            else []
        )
        station_positions = [(s.station_id, [s.lon, s.lat]) for s in stations]
        context = load_context(self.session, self.resources, request)
        job = self._job(request, context, station_positions)
        try:
            params = PlanningParams(**leg_params(request.options, settings.planning_time_budget_s))
            options = RoutingOptions(
                method=request.options.method,
                reserve_wh=request.options.reserve_wh,
                time_budget_s=settings.planning_time_budget_s,
                seed=request.options.seed,
            )
        except ValueError as exc:
            raise UnprocessableError(str(exc)) from exc
        began = time.perf_counter()
        try:
            plan = plan_deliveries(job, context.model.index, context.vehicle, params, options)
        except PlanningTimeoutError as exc:
            raise PlanningTimeout(str(exc)) from exc
        except ValueError as exc:
            raise UnprocessableError(str(exc)) from exc
        finally:
            self.resources.metrics.planning_duration.labels("plan").observe(
                time.perf_counter() - began
            )
        count = len(request.deliveries)
        record = PlanRecord(
            city_id=context.model.city_id,
            city_version=context.model.version,
            vehicle_id=context.vehicle_id,
            status=render.status_of(plan, count),
            request_json=request.model_dump_json(),
            summary_json=json.dumps(render.summary(plan, count)),
            unserved_json=json.dumps(render.unserved(plan)),
            route_json=json.dumps(render.route(plan, context.model.projection)),
        )
        self.plans.add(record)
        self.session.commit()
        return _document(record)

    def _job(
        self,
        request: PlanRequest,
        context: PlanningContext,
        stations: list[tuple[str, list[float]]],
    ) -> DeliveryJob:
        model, radius = context.model, self.resources.settings.max_city_radius_m
        depot_x, depot_y, _ = local_point(model, request.depot, radius, "depot")
        safety_m = request.options.safety_distance_m
        clearance, nearest = model.index.clearance((depot_x, depot_y, 0.0), safety_m + 1.0)
        if clearance < safety_m + VERIFY_SLACK_M:
            building_id = model.index.buildings[nearest].id if nearest is not None else None
            raise DepotInSafetyZone(
                f"the depot is {clearance:.2f} m from building {building_id!r}, inside the "
                f"safety distance of {safety_m:g} m",
                [
                    ErrorItem(
                        id=building_id,
                        reason="depot_in_safety_zone",
                        message="depot inside a building's safety zone",
                    )
                ],
            )
        customers = []
        for index, delivery in enumerate(request.deliveries):
            x, y, _ = local_point(model, delivery.location, radius, f"deliveries[{index}]")
            customers.append(Customer(delivery.id, x, y, delivery.payload_kg))
        charging = []
        for station_id, position in stations:
            x, y, _ = local_point(model, position, radius, f"station {station_id}")
            charging.append(ChargingStation(station_id, x, y))
        return DeliveryJob(depot_x, depot_y, tuple(customers), tuple(charging))

    def _record(self, plan_id: str) -> PlanRecord:
        record = self.plans.get(plan_id)
        if record is None:
            raise PlanNotFound(f"no plan with id {plan_id!r}")
        return record

    def get(self, plan_id: str) -> dict[str, Any]:
        return _document(self._record(plan_id))

    def route(self, plan_id: str) -> dict[str, Any]:
        route: dict[str, Any] = json.loads(self._record(plan_id).route_json)
        return route


def _check_unique_ids(request: PlanRequest) -> None:
    seen: set[str] = set()
    duplicates = []
    for index, delivery in enumerate(request.deliveries):
        if delivery.id in seen:
            duplicates.append(
                ErrorItem(
                    index=index,
                    id=delivery.id,
                    reason="duplicate_id",
                    message="id used by an earlier delivery",
                )
            )
        seen.add(delivery.id)
    if duplicates:
        raise DuplicateDeliveryId(errors=duplicates)


def _document(record: PlanRecord) -> dict[str, Any]:
    return {
        "id": record.id,
        "status": record.status,
        "city_id": record.city_id,
        "city_version": record.city_version,
        "vehicle_id": record.vehicle_id,
        "created_at": record.created_at.isoformat(),
        "summary": json.loads(record.summary_json),
        "unserved": json.loads(record.unserved_json),
        "route": json.loads(record.route_json),
    }
