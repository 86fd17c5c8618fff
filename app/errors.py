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
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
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


DATABASE_RETRY_AFTER_S = 5
"""Retry-After (s) when the database cannot be reached: long enough for a failover or restart,
short enough that a dispatcher's retry loop recovers quickly."""


class DatabaseUnavailable(ProblemError):
    status = 503
    code = "database_unavailable"
    title = "The database cannot be reached; retry later"

    def __init__(self, detail: str | None = None) -> None:
        super().__init__(detail, headers={"Retry-After": str(DATABASE_RETRY_AFTER_S)})


class PlannerBusy(ProblemError):
    status = 503
    code = "planner_busy"
    title = "Every planning slot is busy; retry later"


class Unauthenticated(ProblemError):
    """No credentials (RFC 6750 section 3.1: no error code in the challenge)."""

    status = 401
    code = "unauthenticated"
    title = "An API key is required: send `Authorization: Bearer <key>`"

    def __init__(self, detail: str | None = None) -> None:
        super().__init__(detail, headers={"WWW-Authenticate": 'Bearer realm="planner"'})


class InvalidToken(ProblemError):
    """Credentials were sent but are unknown, revoked or malformed."""

    status = 401
    code = "invalid_token"
    title = "The API key is not valid"

    def __init__(self, detail: str | None = None) -> None:
        super().__init__(
            detail,
            headers={"WWW-Authenticate": 'Bearer realm="planner", error="invalid_token"'},
        )


class Forbidden(ProblemError):
    status = 403
    code = "forbidden"
    title = "The API key's role may not do this"

    def __init__(self, detail: str | None = None) -> None:
        super().__init__(
            detail,
            headers={"WWW-Authenticate": 'Bearer realm="planner", error="insufficient_scope"'},
        )


class KeyNotFound(NotFoundError):
    code = "key_not_found"
    title = "API key not found"


class PayloadTooLarge(ProblemError):
    status = 413
    code = "payload_too_large"
    title = "Request body is too large"


class InvalidCharacters(UnprocessableError):
    code = "invalid_characters"
    title = "The request contains characters the service does not accept"


class TooManyBuildings(UnprocessableError):
    code = "too_many_buildings"
    title = "Too many buildings in one upload"


class TooManyVertices(UnprocessableError):
    code = "too_many_vertices"
    title = "A building has too many vertices"


class TooManyStations(UnprocessableError):
    code = "too_many_stations"
    title = "Too many charging stations in one city"


class UnsupportedSafetyDistance(UnprocessableError):
    code = "unsupported_safety_distance"
    title = "safety_distance_m must be one of the configured values"


class IdempotencyKeyReused(UnprocessableError):
    code = "idempotency_key_reused"
    title = "This Idempotency-Key was used with a different request body"


class IdempotencyInProgress(ProblemError):
    status = 409
    code = "idempotency_request_in_progress"
    title = "A request with this Idempotency-Key is still being processed"


class PreconditionFailed(ProblemError):
    status = 412
    code = "precondition_failed"
    title = "If-Match does not match the current building version"


class TripNotFound(NotFoundError):
    code = "trip_not_found"
    title = "The plan has no such trip"


class PlanOutdated(ProblemError):
    status = 409
    code = "plan_outdated"
    title = "The route no longer keeps the safety distance from the city's current buildings"


class MissionNotVerifiable(UnprocessableError):
    code = "mission_not_verifiable"
    title = "No waypoint mission with these options passes the verifier"


# Asynchronous plan jobs and callbacks (app/jobs/).


class JobNotFound(NotFoundError):
    code = "job_not_found"
    title = "Job not found"


class JobAlreadyFinished(ProblemError):
    status = 409
    code = "job_already_finished"
    title = "The job has already succeeded or failed; it cannot be cancelled"


QUEUE_RETRY_AFTER_S = 5


class QueueUnavailable(ProblemError):
    status = 503
    code = "queue_unavailable"
    title = "The job queue cannot be reached; nothing was stored, retry later"

    def __init__(self, detail: str | None = None) -> None:
        super().__init__(detail, headers={"Retry-After": str(QUEUE_RETRY_AFTER_S)})


class CallbackUrlNotAllowed(UnprocessableError):
    code = "callback_url_not_allowed"
    title = "callback_url is not an address the service may call"


class JobAttemptsExhausted(ProblemError):
    status = 500
    code = "job_attempts_exhausted"
    title = "The job was started too many times without finishing (workers lost or busy)"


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
        401: "Missing (`unauthenticated`) or bad (`invalid_token`) API key; see WWW-Authenticate",
        403: "The key's role may not do this (`forbidden`)",
        404: "Unknown id (or another tenant's)",
        409: "Conflict with the resource's state",
        412: "If-Match does not match the current version (`precondition_failed`)",
        413: "Body larger than the configured limit (`payload_too_large`)",
        422: "Invalid request (see `code` and `errors`)",
        503: "Not ready: `database_unavailable`, `not_ready` or `city_index_building`; retry "
        "after Retry-After",
    }
    return {
        status: {"description": descriptions.get(status, "Error"), "content": PROBLEM_CONTENT}
        for status in statuses
    }


UNGUARDED_PATHS = frozenset({"/healthz"})
"""Operations that touch nothing (no database, no key), so they cannot answer 503."""


def document_problems(openapi: dict[str, Any]) -> dict[str, Any]:
    """Put `Problem` in the components and make every 422 FastAPI generated for request
    validation a problem+json (what `install_handlers` actually answers). Declare the errors
    every operation can give whatever its router says: 401/403 where a key is required, 413
    where there is a body, 503 (database unavailable) wherever the database is touched, so
    the document lists every status a client (or the fuzzer) can actually see."""
    schemas = openapi.setdefault("components", {}).setdefault("schemas", {})
    problem = Problem.model_json_schema(ref_template="#/components/schemas/{model}")
    schemas.update(problem.pop("$defs", {}))
    schemas["Problem"] = problem
    for path, operations in openapi.get("paths", {}).items():
        for operation in operations.values():
            responses = operation.setdefault("responses", {})
            invalid = responses.get("422")
            if invalid is not None and "HTTPValidationError" in str(invalid):
                responses["422"] = problem_responses(422)[422]
            extra: list[int] = []
            if operation.get("security"):
                extra += [401, 403]
            if "requestBody" in operation:
                extra += [413, 422]
            if path not in UNGUARDED_PATHS:
                extra.append(503)
            for status, entry in problem_responses(*extra).items():
                responses.setdefault(str(status), entry)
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


async def _handle_database(_request: Request, exc: Exception) -> JSONResponse:
    """Connection-level database failures (server down, network cut, SQLite locked past its
    busy timeout) are the client's cue to retry, not a bug: 503 with Retry-After. The pool
    pings connections before use, so the first request after recovery succeeds."""
    logger.warning("database unavailable: %s", type(exc).__name__)
    error = DatabaseUnavailable("the database did not answer; retry after Retry-After")
    return problem_response(error.problem(), error.headers)


def is_connection_error(exc: BaseException) -> bool:
    """True for failures of the database connection rather than of a statement."""
    return isinstance(exc, (OperationalError, InterfaceError)) or (
        isinstance(exc, DBAPIError) and exc.connection_invalidated
    )


async def _handle_sqlalchemy(request: Request, exc: Exception) -> JSONResponse:
    if isinstance(exc, DBAPIError) and is_connection_error(exc):
        return await _handle_database(request, exc)
    return await _handle_unexpected(request, exc)


async def _handle_unexpected(_request: Request, exc: Exception) -> JSONResponse:
    logger.exception("unhandled error", exc_info=exc)
    return problem_response(ProblemError().problem())


def install_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ProblemError, _handle_problem)
    app.add_exception_handler(RequestValidationError, _handle_validation)
    app.add_exception_handler(StarletteHTTPException, _handle_http)
    app.add_exception_handler(DBAPIError, _handle_sqlalchemy)
    app.add_exception_handler(Exception, _handle_unexpected)
