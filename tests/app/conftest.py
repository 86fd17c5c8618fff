"""Fixtures: the app in-process on SQLite and, when PLANNER_TEST_POSTGRES_URL is set, on the
real PostgreSQL. Each backend is migrated once per test session (per xdist worker: SQLite in
the worker's temporary directory, PostgreSQL in a schema of its own); each test gets a fresh app
and leaves the tables empty behind it."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import Engine, delete, text

from app.auth.schemas import ROLES, KeyCreate
from app.auth.service import KeyService
from app.db.engine import build_engine
from app.db.migrate import upgrade_to_head
from app.db.models import Base
from app.factory import create_app
from app.settings import Settings

POSTGRES_URL = os.environ.get("PLANNER_TEST_POSTGRES_URL")

BACKENDS = ["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)]


@pytest.fixture(scope="session")
def sqlite_settings(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Settings]:
    path = tmp_path_factory.mktemp("db") / "planner.db"
    settings = Settings(database_url=f"sqlite:///{path}", migrate_on_startup=False)
    yield from _migrated(settings)


@pytest.fixture(scope="session")
def postgres_settings(worker_id: str) -> Iterator[Settings]:
    if not POSTGRES_URL:
        pytest.skip("PLANNER_TEST_POSTGRES_URL is not set")
    schema = f"test_{worker_id}_{os.getpid()}"
    admin = build_engine(Settings(database_url=POSTGRES_URL))
    with admin.begin() as connection:
        connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    settings = Settings(database_url=POSTGRES_URL, database_schema=schema, migrate_on_startup=False)
    try:
        yield from _migrated(settings)
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()


def _migrated(settings: Settings) -> Iterator[Settings]:
    engine = build_engine(settings)
    upgrade_to_head(engine)
    try:
        yield settings
    finally:
        engine.dispose()


@pytest.fixture(params=BACKENDS)
def settings(request: pytest.FixtureRequest) -> Settings:
    fixture = "sqlite_settings" if request.param == "sqlite" else "postgres_settings"
    base: Settings = request.getfixturevalue(fixture)
    return base.model_copy()


@pytest.fixture
def client(settings: Settings) -> Iterator[TestClient]:
    yield from _client(settings)


@pytest.fixture
def make_client(settings: Settings) -> Iterator[Callable[..., TestClient]]:
    """Clients of apps with some settings changed: `make_client(max_deliveries_per_plan=2)`."""
    with ExitStack() as stack:

        def make(**overrides: Any) -> TestClient:
            clients = _client(settings.model_copy(update=overrides))
            stack.callback(lambda: next(clients, None))
            return next(clients)

        yield make


TENANTS = ("default", "other")


def _client(settings: Settings) -> Iterator[TestClient]:
    """A client of a fresh app whose requests carry the admin key of the tenant `default`
    (admin keys hold every role, so tests of other features need not care about roles).
    Keys of every role in the tenants `default` and `other`, and a platform admin key, are in
    `app.state.test_keys`."""
    app = create_app(settings)
    with TestClient(app, raise_server_exceptions=False) as test_client:
        app.state.test_keys = _make_keys(app)
        test_client.headers["Authorization"] = f"Bearer {app.state.test_keys['default']['admin']}"
        yield test_client
        _empty_tables(app.state.resources.engine)


def _make_keys(app: Any) -> dict[str, dict[str, str]]:
    """Tenant keys of every role (the admins are tenant admins) and, as `keys["platform"]
    ["admin"]`, a platform admin of the tenant `default` (as PLANNER_ADMIN_API_KEY makes)."""
    with app.state.resources.sessionmaker() as session:
        service = KeyService(session)
        platform = service.create_platform(KeyCreate(role="admin", tenant="default"))
        principal = service.authenticate(platform.key)
        assert principal is not None and principal.platform
        keys = {"platform": {"admin": platform.key}}
        for tenant in TENANTS:
            keys[tenant] = {
                role: service.create(KeyCreate(role=role, tenant=tenant), principal).key
                for role in ROLES
            }
    return keys


@pytest.fixture
def api_keys(client: TestClient) -> dict[str, dict[str, str]]:
    """`api_keys[tenant][role]`: keys of the `client` fixture's app."""
    keys: dict[str, dict[str, str]] = client.app.state.test_keys  # type: ignore[attr-defined]
    return keys


@pytest.fixture(params=BACKENDS)
def server_environment(
    request: pytest.FixtureRequest, tmp_path: Path, worker_id: str
) -> Iterator[dict[str, str]]:
    """PLANNER_* variables of a real uvicorn (`tests.app.faults.Server`) on a SQLite file or
    in a PostgreSQL schema of its own, with the admin key `SERVER_ADMIN_KEY`."""
    base = {"PLANNER_ADMIN_API_KEY": SERVER_ADMIN_KEY, "PLANNER_LOG_REQUESTS": "false"}
    if request.param == "sqlite":
        yield {**base, "PLANNER_DATABASE_URL": f"sqlite:///{tmp_path / 'server.db'}"}
        return
    if not POSTGRES_URL:
        pytest.skip("PLANNER_TEST_POSTGRES_URL is not set")
    schema = f"server_{worker_id}_{os.getpid()}"
    admin = build_engine(Settings(database_url=POSTGRES_URL))
    with admin.begin() as connection:
        connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        yield {**base, "PLANNER_DATABASE_URL": POSTGRES_URL, "PLANNER_DATABASE_SCHEMA": schema}
    finally:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()


SERVER_ADMIN_KEY = "server-test-admin-key-0123456789"


def bearer(key: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {key}"}


def _empty_tables(engine: Engine) -> None:
    with engine.begin() as connection:
        for table in reversed(Base.metadata.sorted_tables):
            connection.execute(delete(table))
