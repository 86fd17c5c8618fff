"""Issue 10.9: with PLANNER_MIGRATE_ON_STARTUP=true and the database down, the process used
to exit. Now it serves (/healthz 200, /readyz and every other request 503) and retries the
migration in the background; when the database comes back it migrates and is ready."""

from __future__ import annotations

import os
import time
from urllib.parse import urlsplit

import httpx
import pytest
from sqlalchemy import text

from app.db.engine import build_engine
from app.settings import Settings
from tests.app.faults import CuttableProxy, Server, free_port
from tests.app.helpers import assert_problem

KEY = "migrate-test-admin-key-0123456789"
HEADERS = {"Authorization": f"Bearer {KEY}"}


def _environment(url: str, **extra: str) -> dict[str, str]:
    return {
        "PLANNER_DATABASE_URL": url,
        "PLANNER_MIGRATE_ON_STARTUP": "true",
        "PLANNER_ADMIN_API_KEY": KEY,
        "PLANNER_LOG_REQUESTS": "false",
        **extra,
    }


def _assert_serving_but_not_ready(server: Server) -> None:
    with httpx.Client(base_url=server.url, timeout=10) as http:
        assert http.get("/healthz").status_code == 200
        assert_problem(http.get("/readyz"), 503, "not_ready")
        response = http.get("/v1/cities", headers=HEADERS)
        assert response.status_code == 503, response.text
        assert response.headers["Retry-After"] == "5"
        upload = http.post("/v1/cities", json={"name": "x"}, headers=HEADERS)
        assert upload.status_code == 503, upload.text
        assert http.get("/metrics").status_code == 200


def test_an_unreachable_database_leaves_the_process_serving_503() -> None:
    """No database server at all (a closed port): the process stays up and answers 503."""
    url = f"postgresql+psycopg://nobody@127.0.0.1:{free_port()}/planner"
    server = Server(_environment(url))
    server.start(ready_path="/healthz")
    try:
        time.sleep(1.0)  # a retry or two
        assert server.process is not None and server.process.poll() is None
        _assert_serving_but_not_ready(server)
    finally:
        server.stop()


@pytest.mark.postgres
def test_the_migration_runs_when_the_database_comes_back() -> None:
    url = os.environ.get("PLANNER_TEST_POSTGRES_URL")
    if not url:
        pytest.skip("PLANNER_TEST_POSTGRES_URL is not set")
    parts = urlsplit(url.replace("postgresql+psycopg", "postgresql"))
    proxy = CuttableProxy((parts.hostname or "127.0.0.1", parts.port or 5432))
    proxied = url.replace(f"{parts.hostname}:{parts.port or 5432}", f"127.0.0.1:{proxy.port}")
    schema = f"startup_{os.getpid()}"
    admin = build_engine(Settings(database_url=url))
    with admin.begin() as connection:
        connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))
    server = Server(_environment(proxied, PLANNER_DATABASE_SCHEMA=schema))
    try:
        server.start(ready_path="/healthz")
        _assert_serving_but_not_ready(server)
        proxy.restore()
        deadline = time.monotonic() + 60
        while httpx.get(f"{server.url}/readyz", timeout=5).status_code != 200:
            assert time.monotonic() < deadline, "never migrated after the database came back"
            time.sleep(0.5)
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=10) as http:
            assert http.post("/v1/cities", json={"name": "back"}).status_code == 201
    finally:
        server.stop()
        proxy.cut()
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()
