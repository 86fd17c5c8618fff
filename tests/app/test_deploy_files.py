"""What can be checked of the Docker files without Docker: the compose file parses, names the
services, orders migrations before the API, and only sets variables the app reads."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from app.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    yaml = pytest.importorskip("yaml")
    document: dict[str, Any] = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    return document


def test_services_and_ordering(compose: dict[str, Any]) -> None:
    services = compose["services"]
    assert set(services) == {"postgres", "redis", "migrate", "api", "worker"}
    assert "healthcheck" in services["postgres"] and "healthcheck" in services["redis"]
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert services["migrate"]["command"] == ["python", "-m", "app", "migrate"]
    api = services["api"]
    assert api["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert api["depends_on"]["postgres"]["condition"] == "service_healthy"
    for name in ("api", "worker"):
        assert services[name]["depends_on"]["redis"]["condition"] == "service_healthy"
        assert services[name]["depends_on"]["migrate"]["condition"] == (
            "service_completed_successfully"
        )


def test_worker_and_api_share_the_broker_and_the_database(compose: dict[str, Any]) -> None:
    services = compose["services"]
    worker, api = services["worker"], services["api"]
    assert worker["command"][:4] == ["celery", "-A", "app.worker", "worker"]
    assert worker["environment"]["PLANNER_BROKER_URL"] == api["environment"]["PLANNER_BROKER_URL"]
    assert worker["environment"]["PLANNER_BROKER_URL"].startswith("redis://redis:6379/")
    assert (
        worker["environment"]["PLANNER_DATABASE_URL"] == api["environment"]["PLANNER_DATABASE_URL"]
    )
    assert "--save" in services["redis"]["command"]


def test_planner_variables_are_settings(compose: dict[str, Any]) -> None:
    fields = {f"PLANNER_{name.upper()}" for name in Settings.model_fields}
    for name in ("migrate", "api", "worker"):
        environment = compose["services"][name]["environment"]
        assert environment["PLANNER_DATABASE_URL"].startswith("postgresql+psycopg://")
        assert set(environment) <= fields, set(environment) - fields
        assert "@postgres:5432/" in environment["PLANNER_DATABASE_URL"]


def test_dockerfile() -> None:
    text = (ROOT / "Dockerfile").read_text()
    assert text.startswith("#") and "FROM python:3.11-slim" in text
    assert "\nUSER planner" in text
    assert 'CMD ["uvicorn", "app.main:app"' in text
    assert "pip install -c constraints.txt" in text
