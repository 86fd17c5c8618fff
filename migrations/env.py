"""Alembic environment. The app passes its own connection (config.attributes["connection"]);
the `alembic` command line builds an engine from the service's settings (PLANNER_DATABASE_URL,
PLANNER_DATABASE_SCHEMA), so both always migrate the database the app will use."""

from __future__ import annotations

from alembic import context
from sqlalchemy.engine import Connection

from app.db.engine import build_engine
from app.db.models import Base
from app.settings import Settings

target_metadata = Base.metadata


def _run(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=connection.dialect.name == "sqlite",
    )
    with context.begin_transaction():
        context.run_migrations()


def run_online() -> None:
    connection = context.config.attributes.get("connection")
    if connection is not None:
        _run(connection)
        return
    engine = build_engine(Settings())
    try:
        with engine.begin() as new_connection:
            _run(new_connection)
    finally:
        engine.dispose()


if context.is_offline_mode():
    raise SystemExit("offline (--sql) migrations are not supported; run against a database")
run_online()
