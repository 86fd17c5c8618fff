"""HTTP endpoints of a city's charging stations."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request
from fastapi.concurrency import run_in_threadpool

from app.charging_stations.schemas import (
    STATIONS_BODY_SCHEMA,
    StationCollection,
    StationUploadResult,
)
from app.charging_stations.service import StationService
from app.common.json_body import decode_json
from app.common.pagination import Paging
from app.common.responses import GeoJSONResponse
from app.deps import SessionDep
from app.errors import problem_responses

router = APIRouter(prefix="/v1/cities/{city_id}/charging-stations", tags=["charging stations"])

CityId = Annotated[str, Path(max_length=64)]


def station_service(session: SessionDep) -> StationService:
    return StationService(session)


Stations = Annotated[StationService, Depends(station_service)]


@router.put(
    "",
    responses=problem_responses(400, 404, 422),
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "application/geo+json": {"schema": STATIONS_BODY_SCHEMA},
                "application/json": {"schema": STATIONS_BODY_SCHEMA},
            },
        }
    },
)
async def replace_stations(
    city_id: CityId, request: Request, stations: Stations
) -> StationUploadResult:
    """Replace the city's charging stations. Any invalid feature gives 422 listing every one,
    and nothing is stored."""
    body = await request.body()
    return await run_in_threadpool(lambda: stations.replace(city_id, decode_json(body)))


@router.get("", response_class=GeoJSONResponse, responses=problem_responses(404, 422))
def list_stations(city_id: CityId, stations: Stations, page: Paging) -> StationCollection:
    return stations.page(city_id, page)
