"""`python -m app migrate` and `python -m app seed-demo`, as scripts/serve.sh runs them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from fastapi.testclient import TestClient

from app.factory import create_app
from app.settings import Settings

ROOT = Path(__file__).resolve().parents[2]


def _run(database_url: str, *args: str) -> str:
    environment = {**os.environ, "PLANNER_DATABASE_URL": database_url}
    done = subprocess.run(
        [sys.executable, "-m", "app", *args],
        cwd=ROOT,
        env=environment,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    return done.stdout


def test_seed_demo_is_idempotent(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'demo.db'}"
    assert "created" in _run(url, "seed-demo")
    output = _run(url, "seed-demo", "--print-key")
    assert "already present" in output
    key = output.strip().splitlines()[-1].rsplit(" ", 1)[-1]
    with TestClient(create_app(Settings(database_url=url, migrate_on_startup=False))) as client:
        client.headers["Authorization"] = f"Bearer {key}"
        assert client.get("/readyz").status_code == 200
        city = client.get("/v1/cities/demo").json()
        assert city["building_count"] == 30 and city["building_version"] == 1
        stations = client.get("/v1/cities/demo/charging-stations").json()["features"]
        assert len(stations) == 3
        assert client.get("/v1/vehicles/demo").status_code == 200


def test_keys_create_prints_a_working_key_once(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'keys.db'}"
    _run(url, "seed-demo")
    key = _run(url, "keys", "create", "--role", "dispatcher", "--tenant", "default").strip()
    assert key.startswith("uavp_")
    with TestClient(create_app(Settings(database_url=url, migrate_on_startup=False))) as client:
        headers = {"Authorization": f"Bearer {key}"}
        assert client.get("/v1/cities/demo", headers=headers).status_code == 200
        assert client.post("/v1/vehicles", json={}, headers=headers).status_code == 403
        assert client.get("/v1/cities/demo").status_code == 401


def test_an_admin_key_from_the_command_line_is_a_platform_key(tmp_path: Path) -> None:
    """Issue 10.5: the command line makes the bootstrap admin, which manages every tenant's
    keys; an admin key it mints for a tenant manages that tenant's only."""
    url = f"sqlite:///{tmp_path / 'platform.db'}"
    platform = _run(url, "keys", "create", "--role", "admin", "--tenant", "default").strip()
    with TestClient(create_app(Settings(database_url=url, migrate_on_startup=False))) as client:
        client.headers["Authorization"] = f"Bearer {platform}"
        created = client.post("/v1/keys", json={"role": "admin", "tenant": "acme"})
        assert created.status_code == 201 and created.json()["platform"] is False
        tenant_admin = {"Authorization": f"Bearer {created.json()['key']}"}
        other = {"role": "dispatcher", "tenant": "default"}
        assert client.post("/v1/keys", json=other, headers=tenant_admin).status_code == 403
        listed = client.get("/v1/keys").json()["items"]
        assert [item["platform"] for item in listed] == [True, False]
        assert listed[0]["prefix"] is None and platform[:6] not in client.get("/v1/keys").text


def test_migrate(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'm.db'}"
    _run(url, "migrate")
    with TestClient(create_app(Settings(database_url=url, migrate_on_startup=False))) as client:
        assert client.get("/readyz").status_code == 200
