"""HTTP endpoints of delivery plans."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, status
from fastapi.responses import JSONResponse

from app.common.responses import GeoJSONResponse
from app.deps import ResourcesDep, SessionDep
from app.errors import problem_responses
from app.plans.schemas import PlanOut, PlanRequest, RouteCollection
from app.plans.service import PlanService

router = APIRouter(prefix="/v1/plans", tags=["plans"])

PlanId = Annotated[str, Path(max_length=64)]


def plan_service(session: SessionDep, resources: ResourcesDep) -> PlanService:
    return PlanService(session, resources)


Plans = Annotated[PlanService, Depends(plan_service)]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=PlanOut,
    responses=problem_responses(400, 404, 409, 422, 503),
)
def create_plan(body: PlanRequest, plans: Plans) -> JSONResponse:
    """Plan a delivery job from `depot` ([lon, lat], on the ground) in the city's current
    building version, within PLANNER_PLANNING_TIME_BUDGET_S, in a worker thread. Deliveries
    that cannot be served (payload too heavy, inside a building's safety zone, unreachable) are
    listed in `unserved` with a reason; a depot inside a safety zone is `depot_in_safety_zone`.
    Other errors: `too_many_deliveries`, `planning_timeout`, `outside_city`, `city_not_found`,
    `vehicle_not_found`."""
    return JSONResponse(plans.create(body), status_code=status.HTTP_201_CREATED)


@router.get("/{plan_id}", response_model=PlanOut, responses=problem_responses(404))
def get_plan(plan_id: PlanId, plans: Plans) -> JSONResponse:
    return JSONResponse(plans.get(plan_id))


@router.get(
    "/{plan_id}/route",
    response_model=RouteCollection,
    response_class=GeoJSONResponse,
    responses=problem_responses(404),
)
def get_route(plan_id: PlanId, plans: Plans) -> GeoJSONResponse:
    """The plan's route as `application/geo+json` (heights m AGL)."""
    return GeoJSONResponse(plans.route(plan_id))
