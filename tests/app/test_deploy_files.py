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
    assert set(services) == {"postgres", "migrate", "api"}
    assert "healthcheck" in services["postgres"]
    assert services["migrate"]["depends_on"]["postgres"]["condition"] == "service_healthy"
    assert services["migrate"]["command"] == ["python", "-m", "app", "migrate"]
    api = services["api"]
    assert api["depends_on"]["migrate"]["condition"] == "service_completed_successfully"
    assert api["depends_on"]["postgres"]["condition"] == "service_healthy"


def test_planner_variables_are_settings(compose: dict[str, Any]) -> None:
    fields = {f"PLANNER_{name.upper()}" for name in Settings.model_fields}
    for name in ("migrate", "api"):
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
