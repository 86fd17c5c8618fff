"""Liveness, readiness and metrics endpoints."""

from __future__ import annotations

from fastapi import APIRouter, Response
from prometheus_client import CONTENT_TYPE_LATEST, generate_latest
from pydantic import BaseModel
from sqlalchemy.exc import SQLAlchemyError

from app.db.migrate import current_revision
from app.deps import ResourcesDep
from app.errors import NotReady, problem_responses

router = APIRouter(tags=["ops"])


class Health(BaseModel):
    status: str


class Readiness(BaseModel):
    status: str
    database_revision: str


@router.get("/healthz")
def healthz() -> Health:
    """Liveness: the process answers. Touches nothing else."""
    return Health(status="ok")


@router.get("/readyz", responses=problem_responses(503))
def readyz(resources: ResourcesDep) -> Readiness:
    """Readiness: the database answers and is migrated to this code's head revision."""
    try:
        revision = current_revision(resources.engine)
    except SQLAlchemyError as exc:
        raise NotReady("database unreachable") from exc
    if revision != resources.head_revision:
        raise NotReady(
            f"database at revision {revision!r}, code expects {resources.head_revision!r}"
        )
    return Readiness(status="ready", database_revision=revision or "")


@router.get(
    "/metrics",
    response_class=Response,
    responses={
        200: {"content": {CONTENT_TYPE_LATEST: {}}, "description": "Prometheus text format."}
    },
)
def metrics(resources: ResourcesDep) -> Response:
    return Response(generate_latest(resources.metrics.registry), media_type=CONTENT_TYPE_LATEST)
