"""Eight fixed-wing plans and paths at once in a fresh server process, twice with a restart
(issue 10, item 2): the process survives, answers /healthz, and no request answers 500.

The server once died with a general protection fault while four slow fixed-wing paths ran at
once: prepared geometry was shared between the planning threads. The stops sit at street
crossings of a block grid, inside the envelopes of the blocks round them, so every leg tests
the blocks' exact zones and every answer the city's coverage."""

from __future__ import annotations

import itertools
import threading
import time
from collections import Counter

import httpx
import pytest

from tests.app.conftest import SERVER_ADMIN_KEY
from tests.app.faults import Server
from tests.app.helpers import grid_city, lonlat

pytestmark = pytest.mark.slow

HEADERS = {"Authorization": f"Bearer {SERVER_ADMIN_KEY}"}
CLIENTS = 8
ROUND_S = 15.0
CROSSINGS = [(x, y) for x in (-60.0, 0.0, 60.0) for y in (-60.0, 0.0, 60.0)]
"""Street crossings of the 4 x 4 grid (30 m blocks 60 m apart): 21 m from four corners."""
WING = {"vertical_takeoff": False, "min_turn_radius_m": 12.0}
CITY = grid_city(4, spacing_m=60, height=40)
UPLOAD_EVERY_S = 4.0


def _requests(city_id: str) -> itertools.cycle[tuple[str, dict[str, object]]]:
    """Plans of three deliveries and single paths, between crossings, in turn."""
    bodies: list[tuple[str, dict[str, object]]] = []
    for k, depot in enumerate(CROSSINGS):
        others = [c for c in CROSSINGS if c != depot]
        stops = [others[(k + j) % len(others)] for j in (0, 3, 5)]
        bodies.append(
            (
                "/v1/plans",
                {
                    "city_id": city_id,
                    "vehicle": WING,
                    "depot": lonlat(*depot),
                    "deliveries": [
                        {"id": f"d{j}", "location": lonlat(*stop), "payload_kg": 1.0}
                        for j, stop in enumerate(stops)
                    ],
                    "options": {"time_budget_s": 4.0},
                },
            )
        )
        bodies.append(
            (
                "/v1/paths",
                {
                    "city_id": city_id,
                    "vehicle": WING,
                    "start": lonlat(*depot),
                    "goal": lonlat(*stops[0]),
                    "options": {"time_budget_s": 4.0},
                },
            )
        )
    return itertools.cycle(bodies)


def _round(server: Server, city_id: str) -> Counter[int]:
    """CLIENTS threads sending requests for ROUND_S seconds, and the buildings uploaded again
    every UPLOAD_EVERY_S; the statuses they got."""
    statuses: Counter[int] = Counter()
    lock = threading.Lock()
    until = time.monotonic() + ROUND_S

    def client(offset: int) -> None:
        requests = _requests(city_id)
        for _ in range(offset):
            next(requests)
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
            while time.monotonic() < until:
                path, body = next(requests)
                status = http.post(path, json=body).status_code
                with lock:
                    statuses[status] += 1

    def uploader() -> None:
        """A new building version every few seconds: fresh structures, first used by every
        client at once."""
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
            while time.monotonic() < until - UPLOAD_EVERY_S:
                time.sleep(UPLOAD_EVERY_S)
                status = http.put(f"/v1/cities/{city_id}/buildings", json=CITY).status_code
                with lock:
                    statuses[status] += 1

    threads = [threading.Thread(target=client, args=(k,)) for k in range(CLIENTS)]
    threads.append(threading.Thread(target=uploader))
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=ROUND_S + 120)
    return statuses


def test_concurrent_fixed_wing_planning_keeps_the_server_alive(
    server_environment: dict[str, str],
) -> None:
    environment = {
        **server_environment,
        "PLANNER_PLANNING_CONCURRENCY": str(CLIENTS),
        "PLANNER_PLANNING_CONCURRENCY_PER_TENANT": str(CLIENTS),
    }
    server = Server(environment)
    server.start()
    try:
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
            city = http.post("/v1/cities", json={"name": "grid"}).json()
            uploaded = http.put(f"/v1/cities/{city['id']}/buildings", json=CITY)
            assert uploaded.status_code == 200, uploaded.text
        for round_number in range(2):
            if round_number:
                server.stop()
                server.start()
            statuses = _round(server, city["id"])
            assert server.process is not None and server.process.poll() is None, statuses
            assert httpx.get(f"{server.url}/healthz", timeout=5).status_code == 200
            assert 500 not in statuses, statuses
            assert statuses[200] + statuses[201] > 0, statuses
            assert set(statuses) <= {200, 201, 422, 503}, statuses
    finally:
        server.stop()
