"""The service's single error hierarchy and its RFC 9457 rendering.

Every failure a client can see is a `ProblemError` with an HTTP status and a stable `code`; the
one handler installed by `install_handlers` turns it into ``application/problem+json``. Request
validation errors from FastAPI and unexpected exceptions are mapped to the same shape, so a
client never has to parse two error formats.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

PROBLEM_MEDIA_TYPE = "application/problem+json"

logger = logging.getLogger(__name__)


class ErrorItem(BaseModel):
    """One offending item: a feature (`index`, `id`), a delivery (`id`) or a request field."""

    index: int | None = Field(
        default=None, description="Position of the feature or delivery, from 0."
    )
    id: str | None = Field(
        default=None, description="Id of the feature or delivery, when it has one."
    )
    field: str | None = Field(default=None, description="Location of a bad request field.")
    reason: str = Field(description="Stable machine-readable reason.")
    message: str = Field(description="Human-readable explanation.")


class Problem(BaseModel):
    """RFC 9457 problem details, with the service's stable `code` as an extension member."""

    type: str = "about:blank"
    title: str
    status: int
    code: str = Field(description="Stable error code, e.g. `city_not_found`, `no_path`.")
    detail: str | None = None
    errors: list[ErrorItem] | None = None


class ProblemError(Exception):
    """Base of every error the API reports. Subclasses fix `status`, `code` and `title`."""

    status: int = 500
    code: str = "internal_error"
    title: str = "Internal server error"

    def __init__(
        self,
        detail: str | None = None,
        errors: list[ErrorItem] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(detail or self.title)
        self.detail = detail
        self.errors = errors
        self.headers = headers

    def problem(self) -> Problem:
        return Problem(
            title=self.title,
            status=self.status,
            code=self.code,
            detail=self.detail,
            errors=self.errors,
        )


class NotFoundError(ProblemError):
    status = 404
    code = "not_found"
    title = "Not found"


class CityNotFound(NotFoundError):
    code = "city_not_found"
    title = "City not found"


class VehicleNotFound(NotFoundError):
    code = "vehicle_not_found"
    title = "Vehicle not found"


class PlanNotFound(NotFoundError):
    code = "plan_not_found"
    title = "Plan not found"


class MalformedJson(ProblemError):
    status = 400
    code = "malformed_json"
    title = "Request body is not valid JSON"


class UnprocessableError(ProblemError):
    status = 422
    code = "validation_error"
    title = "Request is not valid"


class InvalidGeoJson(UnprocessableError):
    code = "invalid_geojson"
    title = "Body is not a GeoJSON document of the expected type"


class InvalidFeatures(UnprocessableError):
    code = "invalid_features"
    title = "Some features are invalid; nothing was stored"


class NoValidFeatures(UnprocessableError):
    code = "no_valid_features"
    title = "No feature is valid; nothing was stored"


class InvalidCursor(UnprocessableError):
    code = "invalid_cursor"
    title = "Pagination cursor is not valid"


class InvalidVehicle(UnprocessableError):
    code = "invalid_vehicle"
    title = "Vehicle profile is not valid"


class PayloadTooHeavy(UnprocessableError):
    code = "payload_exceeds_capacity"
    title = "Payload exceeds the vehicle's maximum payload"


class OutsideCity(UnprocessableError):
    code = "outside_city"
    title = "Position is too far from the city centre"


class CityNotReady(ProblemError):
    status = 409
    code = "city_has_no_center"
    title = "City has no centre yet: give one at creation or upload buildings first"


class PlanningFailed(UnprocessableError):
    """A leg or plan the planner could not produce; `code` comes from the planner's reason."""

    code = "no_path"
    title = "No safe path"

    def __init__(self, code: str, detail: str, errors: list[ErrorItem] | None = None) -> None:
        super().__init__(detail, errors)
        self.code = code


class TooManyDeliveries(UnprocessableError):
    code = "too_many_deliveries"
    title = "Too many deliveries in one plan"


class DuplicateDeliveryId(UnprocessableError):
    code = "duplicate_delivery_id"
    title = "Delivery ids must be unique"


class DepotInSafetyZone(UnprocessableError):
    code = "depot_in_safety_zone"
    title = "The depot lies inside a building's safety zone"


class PlanningTimeout(UnprocessableError):
    code = "planning_timeout"
    title = "Planning ran out of its time budget"


class CityIndexBuilding(ProblemError):
    status = 503
    code = "city_index_building"
    title = "The city's obstacle index is still being built"


class NotReady(ProblemError):
    status = 503
    code = "not_ready"
    title = "Service not ready"


def problem_response(problem: Problem, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(
        problem.model_dump(exclude_none=True),
        status_code=problem.status,
        media_type=PROBLEM_MEDIA_TYPE,
        headers=headers,
    )


PROBLEM_CONTENT = {PROBLEM_MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}}


def problem_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI `responses` entries declaring problem+json bodies for `statuses` (the schema
    itself is added to the components by `document_problems`)."""
    descriptions = {
        400: "Malformed JSON",
        404: "Unknown id",
        409: "Conflict with the resource's state",
        422: "Invalid request (see `code` and `errors`)",
        503: "Not ready (`not_ready`, or `city_index_building`: retry after Retry-After)",
    }
    return {
        status: {"description": descriptions.get(status, "Error"), "content": PROBLEM_CONTENT}
        for status in statuses
    }


def document_problems(openapi: dict[str, Any]) -> dict[str, Any]:
    """Put `Problem` in the components and make every 422 FastAPI generated for request
    validation a problem+json (what `install_handlers` actually answers)."""
    schemas = openapi.setdefault("components", {}).setdefault("schemas", {})
    problem = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    schemas.update(problem.pop("$defs", {}))
    schemas["Problem"] = problem
    for operations in openapi.get("paths", {}).values():
        for operation in operations.values():
            invalid = operation.get("responses", {}).get("422")
            if invalid is not None and "HTTPValidationError" in str(invalid):
                operation["responses"]["422"] = problem_responses(422)[422]
    schemas.pop("HTTPValidationError", None)
    schemas.pop("ValidationError", None)
    return openapi


def _validation_items(exc: RequestValidationError) -> list[ErrorItem]:
    items = []
    for error in exc.errors():
        location = ".".join(str(part) for part in error.get("loc", ()))
        items.append(
            ErrorItem(field=location or None, reason=str(error.get("type")), message=error["msg"])
        )
    return items


async def _handle_problem(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ProblemError)
    return problem_response(exc.problem(), exc.headers)


async def _handle_validation(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    if any(error.get("type") == "json_invalid" for error in exc.errors()):
        return problem_response(MalformedJson(_validation_items(exc)[0].message).problem())
    error = UnprocessableError("See `errors` for each invalid field.", _validation_items(exc))
    return problem_response(error.problem())


async def _handle_http(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    codes = {400: MalformedJson.code, 404: "not_found", 405: "method_not_allowed"}
    problem = Problem(
        title=str(exc.detail),
        status=exc.status_code,
        code=codes.get(exc.status_code, f"http_{exc.status_code}"),
    )
    return problem_response(problem, dict(exc.headers) if exc.headers else None)


async def _handle_unexpected(_request: Request, exc: Exception) -> JSONResponse:
    logger.exception("unhandled error", exc_info=exc)
    return problem_response(ProblemError().problem())


def install_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ProblemError, _handle_problem)
    app.add_exception_handler(RequestValidationError, _handle_validation)
    app.add_exception_handler(StarletteHTTPException, _handle_http)
    app.add_exception_handler(Exception, _handle_unexpected)
