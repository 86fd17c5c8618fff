"""HTTP endpoints of delivery plans."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Header, Path, status
from fastapi.responses import JSONResponse

from app.auth.deps import DispatcherPrincipal
from app.common.responses import GeoJSONResponse, created
from app.deps import ArrivedDep, ResourcesDep, SessionDep
from app.errors import PROBLEM_MEDIA_TYPE, problem_responses
from app.idempotency.service import normalise_key
from app.plans.schemas import PlanOut, PlanRequest, RouteCollection
from app.plans.service import PlanService

router = APIRouter(prefix="/v1/plans", tags=["plans"])

PlanId = Annotated[str, Path(max_length=64)]


def plan_service(
    session: SessionDep,
    resources: ResourcesDep,
    principal: DispatcherPrincipal,
    arrived_s: ArrivedDep,
) -> PlanService:
    return PlanService(session, resources, principal.tenant_id, arrived_s)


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
    operation_id="createPlan",
    status_code=status.HTTP_201_CREATED,
    response_model=PlanOut,
    responses={
        **created("The plan; `Location` is its URL.", "/v1/plans/{plan_id}"),
        **problem_responses(400, 404, 409, 422, 503),
    },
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
    building version, in a worker thread, within its time budget (`options.time_budget_s`, at
    most and by default PLANNER_PLANNING_TIME_BUDGET_S, 10 s) counted from the request's
    arrival, queueing included: the answer comes within the budget plus 0.25 s
    (`planning_timeout` when it runs out, never a partial route; 503 `planner_busy` with
    Retry-After when no planning slot freed within half the budget). At most
    PLANNER_MAX_DELIVERIES_PER_PLAN deliveries (200; `too_many_deliveries`); request bodies up
    to PLANNER_MAX_REQUEST_BYTES (1 MiB; 413 `payload_too_large`). Deliveries that cannot be
    served (payload too heavy, inside a building's safety zone, unreachable) are listed in
    `unserved` with a reason; a depot inside a safety zone is `depot_in_safety_zone`. Other
    errors: `unsupported_safety_distance`, `outside_city`, `outside_coverage` (the depot, a
    delivery or a planned leg outside the city's coverage), `no_buildings` (409: no coverage),
    `city_not_found`, `vehicle_not_found`. Charging stations the plan must not use (inside a
    building's safety zone at this safety distance, or outside the coverage) are left out and
    listed in `excluded_stations`."""
    key = normalise_key(idempotency_key) if idempotency_key is not None else None
    answer = plans.create(body, key)
    headers = {"Idempotent-Replayed": "true"} if answer.replayed else {}
    if not answer.is_problem:
        headers["Location"] = f"{router.prefix}/{answer.document['id']}"
    return JSONResponse(
        answer.document,
        status_code=answer.status,
        media_type=PROBLEM_MEDIA_TYPE if answer.is_problem else None,
        headers=headers,
    )


@router.get(
    "/{plan_id}", operation_id="getPlan", response_model=PlanOut, responses=problem_responses(404)
)
def get_plan(plan_id: PlanId, plans: Plans) -> JSONResponse:
    return JSONResponse(plans.get(plan_id))


@router.get(
    "/{plan_id}/route",
    operation_id="getPlanRoute",
    response_model=RouteCollection,
    response_class=GeoJSONResponse,
    responses=problem_responses(404),
)
def get_route(plan_id: PlanId, plans: Plans) -> GeoJSONResponse:
    """The plan's route as `application/geo+json` (heights m AGL)."""
    return GeoJSONResponse(plans.route(plan_id))
