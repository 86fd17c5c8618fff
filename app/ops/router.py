"""Liveness, readiness and metrics endpoints."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Request, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from pydantic import BaseModel, ConfigDict
from sqlalchemy.exc import SQLAlchemyError

from app.auth.deps import authenticate
from app.db.migrate import current_revision
from app.deps import ResourcesDep
from app.errors import DATABASE_RETRY_AFTER_S, NotReady, problem_responses

router = APIRouter(tags=["ops"])


class Health(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"status": "ok"}]})

    status: Literal["ok"]


class Readiness(BaseModel):
    model_config = ConfigDict(
        json_schema_extra={"examples": [{"status": "ready", "database_revision": "0003"}]}
    )

    status: Literal["ready"]
    database_revision: str


METRICS_EXAMPLE = """# HELP planner_paths_total POST /v1/paths answers by outcome.
# TYPE planner_paths_total counter
planner_paths_total{outcome="ok"} 42.0
# HELP process_cpu_seconds_total Total user and system CPU time spent in seconds.
# TYPE process_cpu_seconds_total counter
process_cpu_seconds_total 12.5
"""


@router.get("/healthz", operation_id="getHealth")
def healthz() -> Health:
    """Liveness: the process answers. Touches nothing else."""
    return Health(status="ok")


@router.get("/readyz", operation_id="getReadiness", responses=problem_responses(503))
def readyz(resources: ResourcesDep) -> Readiness:
    """Readiness: the database answers and is migrated to this code's head revision."""
    retry = {"Retry-After": str(DATABASE_RETRY_AFTER_S)}
    try:
        revision = current_revision(resources.engine)
    except SQLAlchemyError as exc:
        raise NotReady("database unreachable", headers=retry) from exc
    if revision != resources.head_revision:
        raise NotReady(
            f"database at revision {revision!r}, code expects {resources.head_revision!r}",
            headers=retry,
        )
    return Readiness(status="ready", database_revision=revision or "")


@router.get(
    "/metrics",
    operation_id="getMetrics",
    response_class=Response,
    responses={
        200: {
            "content": {CONTENT_TYPE_LATEST: {"example": METRICS_EXAMPLE}},
            "description": "Prometheus text format: the service's metrics, and the process, "
            "platform and garbage collector collectors (`process_*`, `python_info`, "
            "`python_gc_*`).",
        },
        **problem_responses(401),
    },
)
def metrics(request: Request, resources: ResourcesDep) -> Response:
    """Prometheus metrics. Open unless PLANNER_METRICS_REQUIRE_KEY=true, then any key (the
    database is touched only then, so metrics answer while it is down)."""
    if resources.settings.metrics_require_key:
        resources.require_migrated()
        with resources.sessionmaker() as session:
            authenticate(request, session)
    return Response(generate_latest(resources.metrics.registry), media_type=CONTENT_TYPE_LATEST)
