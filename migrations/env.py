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
    """On SQLite, foreign keys are off while migrating: batch mode rebuilds a table by copying
    it and dropping the original, and with foreign keys on, dropping `cities` would cascade and
    delete every plan, building and station that refers to it. The pragma only takes effect
    outside a transaction, so it is the first statement on the connection; the references are
    checked once the migrations are done, and the caller discards the connection afterwards
    (`app.db.migrate.upgrade_to_head`) so no request ever runs with foreign keys off."""
    sqlite = connection.dialect.name == "sqlite"
    if sqlite:
        connection.exec_driver_sql("PRAGMA foreign_keys=OFF")
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=sqlite,
    )
    with context.begin_transaction():
        context.run_migrations()
    if sqlite:
        broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
        if broken:
            raise RuntimeError(f"migration left dangling references: {broken[:5]}")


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
