"""Issue 10.4: concurrent PUT .../charging-stations against a real server. On PostgreSQL four
concurrent uploads of 400 stations each answered 200 and left 1,600 (merged, over the 1,000
limit); with equal ids 14 of 20 answered 500. Each replacement now runs under the city row
lock: the city holds exactly one upload, every answer is 200."""

from __future__ import annotations

import threading
from typing import Any

import httpx
import pytest

from tests.app.conftest import SERVER_ADMIN_KEY
from tests.app.faults import Server
from tests.app.helpers import CENTER, building, collection, lonlat

HEADERS = {"Authorization": f"Bearer {SERVER_ADMIN_KEY}"}


def _stations(prefix: str, count: int) -> dict[str, Any]:
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "id": f"{prefix}{i}",
                "properties": {"name": prefix},
                "geometry": {"type": "Point", "coordinates": lonlat(i % 40 * 10.0, i // 40 * 10.0)},
            }
            for i in range(count)
        ],
    }


def _concurrently(url: str, path: str, bodies: list[dict[str, Any]]) -> list[int]:
    barrier = threading.Barrier(len(bodies))
    statuses: list[int] = [0] * len(bodies)

    def put(number: int) -> None:
        with httpx.Client(base_url=url, headers=HEADERS, timeout=120) as http:
            barrier.wait()
            statuses[number] = http.put(path, json=bodies[number]).status_code

    threads = [threading.Thread(target=put, args=(n,)) for n in range(len(bodies))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=300)
    return statuses


def _stored(http: httpx.Client, city_id: str) -> list[dict[str, Any]]:
    page = http.get(f"/v1/cities/{city_id}/charging-stations", params={"limit": 1000})
    assert page.status_code == 200 and page.json()["next_cursor"] is None
    features: list[dict[str, Any]] = page.json()["features"]
    return features


@pytest.mark.slow
def test_concurrent_replacements_keep_one_upload(server_environment: dict[str, str]) -> None:
    server = Server(server_environment)
    server.start()
    try:
        with httpx.Client(base_url=server.url, headers=HEADERS, timeout=60) as http:
            city = http.post("/v1/cities", json={"name": "c", "center": list(CENTER)})
            city_id = city.json()["id"]
            # Stations are checked against the buildings and their coverage: four sheds at the
            # corners put every station of the 400 x 90 m grid inside it, none near a building.
            sheds = collection(
                *(
                    building(x, y, size_m=5.0, feature_id=f"shed{x}{y}")
                    for x in (-40.0, 430.0)
                    for y in (-40.0, 130.0)
                )
            )
            assert http.put(f"/v1/cities/{city_id}/buildings", json=sheds).status_code == 200
            path = f"/v1/cities/{city_id}/charging-stations"

            distinct = [_stations(f"u{n}-", 400) for n in range(4)]
            assert _concurrently(server.url, path, distinct) == [200] * 4
            stored = _stored(http, city_id)
            assert len(stored) == 400
            assert len({feature["properties"]["name"] for feature in stored}) == 1

            equal_ids = [_stations("s", 50) for _ in range(20)]
            for number, body in enumerate(equal_ids):
                for feature in body["features"]:
                    feature["properties"]["name"] = f"upload-{number}"
            assert _concurrently(server.url, path, equal_ids) == [200] * 20
            stored = _stored(http, city_id)
            assert sorted(feature["id"] for feature in stored) == sorted(f"s{i}" for i in range(50))
            assert len({feature["properties"]["name"] for feature in stored}) == 1
    finally:
        server.stop()
