"""Delivery jobs: validate, load the city version and stations, plan off the event loop within
the time budget, store the answer, and read it back unchanged."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from app.charging_stations.repository import StationRepository
from app.cities.service import CityService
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
from app.idempotency.service import IdempotencyStore, Stored, fingerprint, purge_expired
from app.paths.schemas import leg_params
from app.planning import (
    PlanningContext,
    check_safety_distance,
    load_context,
    local_point,
    planning_slot,
    prepare_layer,
)
from app.plans import render
from app.plans.models import PlanRecord
from app.plans.repository import PlanRepository
from app.plans.schemas import PlanRequest
from app.resources import Resources
from core.leg_planner import VERIFY_SLACK_M
from core.model import PlanningParams, PlanningTimeoutError
from core.routing import plan_deliveries
from core.routing.types import ChargingStation, Customer, DeliveryJob, RoutingOptions


@dataclass(frozen=True)
class PlanAnswer:
    """What POST /v1/plans answers: a plan (201) or, replayed for an Idempotency-Key, the
    problem the first request got."""

    status: int
    document: dict[str, Any]
    is_problem: bool = False
    replayed: bool = False
    job_id: str | None = None
    """A replayed key whose first request became an asynchronous job (202): app/jobs/ answers."""


class PlanService:
    def __init__(self, session: Session, resources: Resources, tenant_id: str) -> None:
        self.session = session
        self.resources = resources
        self.tenant_id = tenant_id
        self.plans = PlanRepository(session)

    def create(self, request: PlanRequest, idempotency_key: str | None = None) -> PlanAnswer:
        if idempotency_key is None:
            return PlanAnswer(201, self._counted(request, None))
        store = self.idempotency_store()
        claim = store.claim(idempotency_key, fingerprint(request))
        if isinstance(claim, Stored):
            if claim.job_id is not None:
                return PlanAnswer(claim.status, {}, replayed=True, job_id=claim.job_id)
            if claim.problem is not None:
                return PlanAnswer(claim.status, claim.problem, is_problem=True, replayed=True)
            assert claim.plan_id is not None
            return PlanAnswer(claim.status, self.get(claim.plan_id), replayed=True)
        try:
            return PlanAnswer(201, self._counted(request, (store, claim)))
        except ProblemError as error:
            store.fail(claim, error)
            raise
        except BaseException:
            store.release(claim)
            raise

    def idempotency_store(self) -> IdempotencyStore:
        """The tenant's keys (purged of expired ones at most hourly); a claim is abandoned
        once older than any request can run."""
        settings = self.resources.settings
        if self.resources.idempotency_purge.due():
            purge_expired(self.session)
        return IdempotencyStore(
            self.session,
            self.tenant_id,
            settings.idempotency_ttl_s,
            stale_after_s=2 * settings.planning_time_budget_s + settings.index_wait_s + 60,
        )

    def _counted(self, request: PlanRequest, claim: tuple[IdempotencyStore, int] | None) -> Any:
        metrics = self.resources.metrics
        try:
            document = self._create(request, claim)
        except ProblemError as error:
            metrics.plans.labels(error.code).inc()
            raise
        metrics.plans.labels(document["status"]).inc()
        return document

    def _create(
        self, request: PlanRequest, claim: tuple[IdempotencyStore, int] | None
    ) -> dict[str, Any]:
        record = self.compute(request)
        self.plans.add(record)
        if claim is not None:
            store, claim_id = claim
            store.complete(claim_id, record.id)
        self.session.commit()
        return _document(record)

    def validate(self, request: PlanRequest) -> None:
        """The checks that need no planning: what an asynchronous job is refused for at once."""
        settings = self.resources.settings
        check_safety_distance(request.options.safety_distance_m, settings)
        if len(request.deliveries) > settings.max_deliveries_per_plan:
            raise TooManyDeliveries(
                f"{len(request.deliveries)} deliveries; at most "
                f"{settings.max_deliveries_per_plan} per plan"
            )
        _check_unique_ids(request)
        CityService(self.session, self.resources, self.tenant_id).require(request.city_id)

    def compute(self, request: PlanRequest) -> PlanRecord:
        """The one plan computation, of the synchronous answer and of a job's worker alike:
        validate, load the city version, plan within the budget, render. The record is not
        added to the session: the caller stores it with its own bookkeeping."""
        settings = self.resources.settings
        self.validate(request)
        stations = (
            StationRepository(self.session).all(request.city_id)
            if request.options.use_charging_stations
            else []
        )
        station_positions = [(s.station_id, [s.lon, s.lat]) for s in stations]
        context = load_context(self.session, self.resources, request, self.tenant_id)
        job = self._job(request, context, station_positions)
        with planning_slot(self.resources):
            # The budget starts with the slot, once the version's index is ready: waiting for
            # either has its own bound (503 planner_busy / city_index_building).
            deadline = time.monotonic() + settings.planning_time_budget_s
            budget_s = prepare_layer(context.model, request.options.safety_distance_m, deadline)
            try:
                params = PlanningParams(**leg_params(request.options, budget_s))
                options = RoutingOptions(
                    method=request.options.method,
                    reserve_wh=request.options.reserve_wh,
                    time_budget_s=budget_s,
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
            tenant_id=self.tenant_id,
            city_id=context.model.city_id,
            city_version=context.model.version,
            vehicle_id=context.vehicle_id,
            status=render.status_of(plan, count),
            request_json=request.model_dump_json(),
            summary_json=json.dumps(render.summary(plan, count)),
            unserved_json=json.dumps(render.unserved(plan)),
            route_json=json.dumps(render.route(plan, context.model.projection)),
        )
        return record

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
        record = self.plans.get(plan_id, self.tenant_id)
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
