"""The app factory: `create_app(settings)` wires routers, error handlers and metrics; its
lifespan builds the engine and caches, migrates the database, and disposes them on shutdown."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi.concurrency import run_in_threadpool

from app.charging_stations.router import router as stations_router
from app.cities.router import router as cities_router
from app.db.migrate import upgrade_to_head
from app.errors import document_problems, install_handlers
from app.ops.metrics import Metrics, RequestTimer
from app.ops.router import router as ops_router
from app.paths.router import router as paths_router
from app.plans.router import router as plans_router
from app.resources import build_resources
from app.settings import Settings
from app.vehicles.router import router as vehicles_router

DESCRIPTION = """Plans safe, flyable, energy-feasible 3D routes for delivery drones in real cities.

All positions are GeoJSON (RFC 7946) `[lon, lat]` or `[lon, lat, height]` in WGS84. **Heights
are metres above the ground (AGL)**; a position without a height is on the ground, and take-off
and landing are part of each leg. Every FeatureCollection returned carries
`"altitude_reference": "AGL"`. Field names carry their units. Errors are RFC 9457
`application/problem+json` with a stable `code`.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """A new app with its own engine, caches and metrics registry (tests build many)."""
    settings = settings or Settings()
    metrics = Metrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        resources = build_resources(settings, metrics)
        if settings.migrate_on_startup:
            await run_in_threadpool(upgrade_to_head, resources.engine)
        app.state.resources = resources
        try:
            yield
        finally:
            resources.engine.dispose()

    app = PlannerAPI(
        title="UAV route planner",
        version="1.0.0",
        description=DESCRIPTION,
        lifespan=lifespan,
    )
    install_handlers(app)
    app.add_middleware(RequestTimer, metrics=metrics)
    for router in (
        ops_router,
        cities_router,
        stations_router,
        vehicles_router,
        paths_router,
        plans_router,
    ):
        app.include_router(router)
    return app


class PlannerAPI(FastAPI):
    """FastAPI whose OpenAPI document declares the problem+json errors the handlers answer."""

    def openapi(self) -> dict[str, Any]:
        if self.openapi_schema is None:
            self.openapi_schema = document_problems(super().openapi())
        return self.openapi_schema
