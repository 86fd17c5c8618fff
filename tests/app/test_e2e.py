"""End to end over real HTTP: uvicorn in a subprocess on a free loopback port with a fresh
SQLite file; upload a city, plan a job, and check every returned leg with the core's verifier
against the buildings as uploaded."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from app.demo import DEMO_CENTER, demo_buildings, demo_stations
from tests.app.helpers import min_clearance_m

ROOT = Path(__file__).resolve().parents[2]
E2E_KEY = "e2e-admin-key-0123456789abcdef"


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port: int = probe.getsockname()[1]
        return port


@pytest.fixture
def server(tmp_path: Path) -> Iterator[str]:
    port = _free_port()
    environment = {
        **os.environ,
        "PLANNER_DATABASE_URL": f"sqlite:///{tmp_path / 'e2e.db'}",
        "PLANNER_ADMIN_API_KEY": E2E_KEY,
    }
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "uvicorn",
            "app.main:app",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
        ],
        cwd=ROOT,
        env=environment,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{url}/readyz", timeout=1).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert process.poll() is None, process.stderr.read() if process.stderr else ""
            assert time.monotonic() < deadline, "server did not become ready"
            time.sleep(0.2)
        yield url
    finally:
        process.terminate()
        process.wait(timeout=30)


def test_upload_plan_and_verify_over_http(server: str) -> None:
    headers = {"Authorization": f"Bearer {E2E_KEY}"}
    with httpx.Client(base_url=server, timeout=60, headers=headers) as http:
        city_id = http.post("/v1/cities", json={"name": "e2e"}).json()["id"]
        buildings = demo_buildings()
        upload = http.put(f"/v1/cities/{city_id}/buildings", json=buildings)
        assert upload.status_code == 200, upload.text
        assert (
            http.put(f"/v1/cities/{city_id}/charging-stations", json=demo_stations()).status_code
            == 200
        )
        vehicle_id = http.post("/v1/vehicles", json={"battery_wh": 400}).json()["id"]
        center = http.get(f"/v1/cities/{city_id}").json()["center"]
        lon, lat = DEMO_CENTER
        job = {
            "city_id": city_id,
            "vehicle_id": vehicle_id,
            "depot": [lon - 0.0036, lat - 0.0004],
            "deliveries": [
                {"id": "north", "location": [lon + 0.0008, lat + 0.0012], "payload_kg": 2},
                {"id": "east", "location": [lon + 0.0044, lat + 0.0004], "payload_kg": 1},
                {"id": "west", "location": [lon - 0.0036, lat + 0.0012], "payload_kg": 1.5},
            ],
        }
        response = http.post("/v1/plans", json=job)
        assert response.status_code == 201, response.text
        plan = response.json()
        assert plan["status"] == "complete", plan["unserved"]
        legs = [f for f in plan["route"]["features"] if f["geometry"]["type"] == "LineString"]
        assert legs
        for leg in legs:
            clearance = min_clearance_m(
                leg["geometry"]["coordinates"], buildings, center=(center[0], center[1])
            )
            assert clearance >= 5.0 - 0.01, leg["properties"]
        route = http.get(f"/v1/plans/{plan['id']}/route")
        assert route.headers["content-type"].startswith("application/geo+json")
        metrics = http.get("/metrics").text
        assert 'planner_plans_total{outcome="complete"} 1.0' in metrics
