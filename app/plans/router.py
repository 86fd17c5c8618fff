"""HTTP endpoints of delivery plans."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Header, Path, status
from fastapi.responses import JSONResponse

from app.auth.deps import DispatcherPrincipal
from app.common.responses import GeoJSONResponse
from app.deps import ResourcesDep, SessionDep
from app.errors import PROBLEM_MEDIA_TYPE, problem_responses
from app.idempotency.service import normalise_key
from app.plans.schemas import PlanOut, PlanRequest, RouteCollection
from app.plans.service import PlanService

router = APIRouter(prefix="/v1/plans", tags=["plans"])

PlanId = Annotated[str, Path(max_length=64)]


def plan_service(
    session: SessionDep, resources: ResourcesDep, principal: DispatcherPrincipal
) -> PlanService:
    return PlanService(session, resources, principal.tenant_id)


Plans = Annotated[PlanService, Depends(plan_service)]

IDEMPOTENCY_DESCRIPTION = (
    "draft-ietf-httpapi-idempotency-key-header: a client-chosen unique string (1-255 printable "
    'ASCII characters; sent as a structured-field string `"..."` or bare). A retry with the '
    "same key and the same body answers the first request's status and body (a replayed answer "
    "carries `Idempotent-Replayed: true`), also after a restart; the same key with another body "
    "answers 422 `idempotency_key_reused`; a retry while the first is still planning answers 409 "
    "`idempotency_request_in_progress`. Keys are per tenant and kept PLANNER_IDEMPOTENCY_TTL_S "
    "(24 h). An empty, longer or non-ASCII key is 422 `invalid_idempotency_key`."
)


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=PlanOut,
    responses=problem_responses(400, 404, 409, 422, 503),
)
def create_plan(
    body: PlanRequest,
    plans: Plans,
    idempotency_key: Annotated[
        str | None,
        Header(
            alias="Idempotency-Key",
            description=IDEMPOTENCY_DESCRIPTION,
            json_schema_extra={"minLength": 1, "maxLength": 257, "pattern": r"^[ -~]*[!-~][ -~]*$"},
        ),
    ] = None,
) -> JSONResponse:
    """Plan a delivery job from `depot` ([lon, lat], on the ground) in the city's current
    building version, within PLANNER_PLANNING_TIME_BUDGET_S (10 s; `planning_timeout` when it
    runs out, never a partial route), in a worker thread. At most
    PLANNER_MAX_DELIVERIES_PER_PLAN deliveries (200; `too_many_deliveries`); request bodies up
    to PLANNER_MAX_REQUEST_BYTES (1 MiB; 413 `payload_too_large`). Deliveries that cannot be
    served (payload too heavy, inside a building's safety zone, unreachable) are listed in
    `unserved` with a reason; a depot inside a safety zone is `depot_in_safety_zone`. Other
    errors: `unsupported_safety_distance`, `outside_city`, `city_not_found`,
    `vehicle_not_found`."""
    key = normalise_key(idempotency_key) if idempotency_key is not None else None
    answer = plans.create(body, key)
    return JSONResponse(
        answer.document,
        status_code=answer.status,
        media_type=PROBLEM_MEDIA_TYPE if answer.is_problem else None,
        headers={"Idempotent-Replayed": "true"} if answer.replayed else None,
    )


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
