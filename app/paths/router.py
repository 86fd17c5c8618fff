"""HTTP endpoint of single legs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends

from app.auth.deps import DispatcherPrincipal
from app.common.responses import GeoJSONResponse
from app.deps import ResourcesDep, SessionDep
from app.errors import problem_responses
from app.paths.schemas import PathFeature, PathRequest
from app.paths.service import PathService

router = APIRouter(prefix="/v1/paths", tags=["paths"])


def path_service(
    session: SessionDep, resources: ResourcesDep, principal: DispatcherPrincipal
) -> PathService:
    return PathService(session, resources, principal.tenant_id)


Paths = Annotated[PathService, Depends(path_service)]


@router.post(
    "",
    response_model=PathFeature,
    response_class=GeoJSONResponse,
    responses=problem_responses(400, 404, 409, 422, 503),
)
def plan_path(body: PathRequest, paths: Paths) -> GeoJSONResponse:
    """Plan one leg from `start` to `goal` ([lon, lat] on the ground or [lon, lat, height],
    height m AGL) in the city's current building version. Runs in a worker thread within
    PLANNER_PLANNING_TIME_BUDGET_S (10 s by default; `planning_timeout` when it runs out, never a
    partial path). `options.safety_distance_m` must be one of PLANNER_SAFETY_DISTANCES_M (2, 5,
    10, 20 by default; else `unsupported_safety_distance`). Errors: `start_in_safety_zone`,
    `goal_in_safety_zone`, `no_path`, `no_room_to_climb_out` / `no_room_to_glide_in` (a
    fixed-wing vehicle has no room at that end: move the pad), `above_max_altitude`,
    `planning_timeout`, `payload_exceeds_capacity`, `outside_city`, `city_not_found`,
    `vehicle_not_found`."""
    return GeoJSONResponse(paths.plan(body))
