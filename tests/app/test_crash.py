"""SIGKILL during an upload and during plans: the restarted server shows no partial version,
every plan answered 201 is still readable, and the database is consistent. Real uvicorn
processes on SQLite files and (when configured) PostgreSQL."""

from __future__ import annotations

import contextlib
import sqlite3
import threading
import time

import httpx

from tests.app.conftest import SERVER_ADMIN_KEY
from tests.app.faults import Server
from tests.app.helpers import CENTER, grid_city, lonlat

HEADERS = {"Authorization": f"Bearer {SERVER_ADMIN_KEY}"}


def _assert_consistent_city(http: httpx.Client, city_id: str) -> int:
    city = http.get(f"/v1/cities/{city_id}").json()
    version, count = city["building_version"], city["building_count"]
    seen, cursor = 0, None
    while True:
        params = {"limit": 1000, **({"cursor": cursor} if cursor else {})}
        page = http.get(f"/v1/cities/{city_id}/buildings", params=params)
        assert page.status_code == 200, page.text
        body = page.json()
        assert body["version"] == version
        seen += len(body["features"])
        cursor = body["next_cursor"]
        if cursor is None:
            break
    assert seen == count, (version, seen, count)
    return int(version)


def _in_background(target: object) -> threading.Thread:
    thread = threading.Thread(target=target, daemon=True)  # type: ignore[arg-type]
    thread.start()
    return thread


def test_sigkill_during_upload_and_plans(server_environment: dict[str, str]) -> None:
    environment = server_environment
    server = Server(environment)
    server.start()
    try:
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
            big = http.post("/v1/cities", json={"name": "big", "center": list(CENTER)}).json()
            small = http.post("/v1/cities", json={"name": "small", "center": list(CENTER)})
            small_id = small.json()["id"]
            assert (
                http.put(f"/v1/cities/{big['id']}/buildings", json=grid_city(4)).status_code == 200
            )
            assert http.put(f"/v1/cities/{small_id}/buildings", json=grid_city()).status_code == 200
            vehicle_id = http.post("/v1/vehicles", json={}).json()["id"]
        document = grid_city(60, spacing_m=60.0, height=20.0)  # 3,600 buildings
        for number, feature in enumerate(document["features"]):
            feature["id"] = f"b{number}"

        for delay_s in (0.4, 0.7, 1.0):

            def upload() -> None:
                with (
                    httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http,
                    contextlib.suppress(httpx.TransportError),
                ):
                    http.put(f"/v1/cities/{big['id']}/buildings", json=document)

            thread = _in_background(upload)
            time.sleep(delay_s)
            server.kill()
            thread.join(timeout=30)
            server.start()
            with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
                _assert_consistent_city(http, big["id"])

        answered: list[str] = []
        stop = threading.Event()

        def plans() -> None:
            with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
                number = 0
                while not stop.is_set():
                    number += 1
                    try:
                        response = http.post(
                            "/v1/plans",
                            json={
                                "city_id": small_id,
                                "vehicle_id": vehicle_id,
                                "depot": lonlat(-150, -150),
                                "deliveries": [
                                    {"id": "a", "location": lonlat(150, 150), "payload_kg": 1},
                                    {"id": "b", "location": lonlat(-150, 150), "payload_kg": 1},
                                ],
                            },
                            headers={"Idempotency-Key": f"crash-{number}"},
                        )
                    except httpx.TransportError:
                        return
                    if response.status_code == 201:
                        answered.append(response.json()["id"])

        thread = _in_background(plans)
        time.sleep(2.0)
        server.kill()
        stop.set()
        thread.join(timeout=30)
        assert answered, "no plan was answered before the kill"
        server.start()
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
            for plan_id in answered:
                response = http.get(f"/v1/plans/{plan_id}")
                assert response.status_code == 200, plan_id
                assert response.json()["city_version"] == 1
            _assert_consistent_city(http, big["id"])
    finally:
        server.stop()
    url = environment["PLANNER_DATABASE_URL"]
    if url.startswith("sqlite:///"):
        with sqlite3.connect(url.removeprefix("sqlite:///")) as connection:
            assert connection.execute("PRAGMA integrity_check").fetchone() == ("ok",)
            assert connection.execute("PRAGMA foreign_key_check").fetchall() == []
