"""The migrations run forwards and backwards on both databases and match the models."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import Engine, inspect, text

from app.db.engine import build_engine
from app.db.migrate import alembic_config, current_revision, head_revision, upgrade_to_head
from app.db.models import Base
from app.settings import Settings


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def engine(request: pytest.FixtureRequest, tmp_path: Path, worker_id: str) -> Iterator[Engine]:
    if request.param == "sqlite":
        built = build_engine(Settings(database_url=f"sqlite:///{tmp_path / 'm.db'}"))
        yield built
        built.dispose()
        return
    url = os.environ.get("PLANNER_TEST_POSTGRES_URL")
    if not url:
        pytest.skip("PLANNER_TEST_POSTGRES_URL is not set")
    schema = f"migrations_{worker_id}_{os.getpid()}"
    admin = build_engine(Settings(database_url=url))
    with admin.begin() as connection:
        connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    built = build_engine(Settings(database_url=url, database_schema=schema))
    try:
        yield built
    finally:
        built.dispose()
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


def test_upgrade_downgrade_upgrade(engine: Engine) -> None:
    upgrade_to_head(engine)
    assert current_revision(engine) == head_revision()
    config = alembic_config()
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        command.downgrade(config, "base")
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    upgrade_to_head(engine)
    assert current_revision(engine) == head_revision()


def test_models_match_migrations(engine: Engine) -> None:
    upgrade_to_head(engine)
    with engine.connect() as connection:
        differences = compare_metadata(MigrationContext.configure(connection), Base.metadata)
    assert differences == []
