"""Service configuration, read from the environment with the prefix ``PLANNER_``.

Every limit and default the service applies lives here, so an operator can see and change them in
one place and the OpenAPI descriptions can quote them.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_DATABASE_URL = "sqlite:///./var/planner.db"


class Settings(BaseSettings):
    """Settings of one app instance (``create_app(settings)``); tests pass their own."""

    model_config = SettingsConfigDict(env_prefix="PLANNER_", extra="ignore")

    database_url: str = Field(
        default=DEFAULT_DATABASE_URL,
        description="SQLAlchemy URL: sqlite:///path or postgresql+psycopg://user@host/db.",
    )
    database_schema: str | None = Field(
        default=None,
        description="PostgreSQL schema to use (search_path); None uses the server's default.",
    )
    migrate_on_startup: bool = Field(
        default=True, description="Run `alembic upgrade head` when the app starts."
    )
    planning_time_budget_s: float = Field(
        default=10.0, gt=0, le=600, description="Wall-clock budget of one path or plan request."
    )
    storey_height_m: float = Field(
        default=3.0,
        gt=0,
        le=10,
        description="Height of one storey when a height comes from levels.",
    )
    max_building_height_m: float = Field(
        default=1000.0, gt=0, description="Heights above this are rejected as absurd."
    )
    max_city_radius_m: float = Field(
        default=50_000.0,
        gt=0,
        description="Features farther than this from the city centre are rejected.",
    )
    default_safety_distance_m: float = Field(
        default=5.0,
        gt=0,
        le=100,
        description="Safety distance when a request gives none; its index is built at upload.",
    )
    warm_index_on_upload: bool = Field(
        default=True,
        description="Build a new version's obstacle index in the background after an upload.",
    )
    index_wait_s: float = Field(
        default=10.0,
        ge=0,
        le=600,
        description="How long a request waits for a city version's obstacle index being built "
        "before answering 503 city_index_building with Retry-After.",
    )
    max_deliveries_per_plan: int = Field(default=200, gt=0)
    obstacle_cache_size: int = Field(
        default=8, gt=0, description="City versions whose obstacle index is kept in memory."
    )
    default_page_size: int = Field(default=100, gt=0)
    max_page_size: int = Field(default=1000, gt=0)

    def sqlite_path(self) -> Path | None:
        """The file behind a SQLite URL (None for memory or other databases)."""
        prefix = "sqlite:///"
        if not self.database_url.startswith(prefix):
            return None
        path = self.database_url[len(prefix) :]
        return None if path in ("", ":memory:") else Path(path)
