"""HTTP conventions (issue 9.5): `Location` on every 201, gzip for answers over 1 kB when the
client accepts it (streamed, and composed with the body limit and the access log), and the
process, platform and GC collectors in /metrics."""

from __future__ import annotations

import asyncio
import gzip
import json
import logging
import zlib
from collections.abc import AsyncIterator
from typing import Any

import pytest
from fastapi.responses import StreamingResponse
from fastapi.testclient import TestClient
from starlette.types import Message

from app.factory import GZIP_MINIMUM_BYTES, create_app
from app.settings import Settings
from tests.app.helpers import assert_problem, city_with_buildings, lonlat

IDENTITY = {"Accept-Encoding": "identity"}
GZIP = {"Accept-Encoding": "gzip"}


def _plan_body(client: TestClient) -> dict[str, Any]:
    city_id = city_with_buildings(client)
    vehicle_id = client.post("/v1/vehicles", json={}).json()["id"]
    return {
        "city_id": city_id,
        "vehicle_id": vehicle_id,
        "depot": lonlat(-150, -150),
        "deliveries": [{"id": "a", "location": lonlat(150, 150), "payload_kg": 1.0}],
    }


# -- Location --------------------------------------------------------------------------------


def test_every_created_resource_has_a_location_that_reads_it(client: TestClient) -> None:
    created = {
        "/v1/cities": {"name": "somewhere"},
        "/v1/vehicles": {"name": "drone"},
        "/v1/keys": {"role": "dispatcher", "tenant": "default"},
    }
    for collection, body in created.items():
        response = client.post(collection, json=body)
        assert response.status_code == 201, response.text
        location = response.headers["Location"]
        assert location == f"{collection}/{response.json()['id']}"
        read = client.get(location)
        assert read.status_code == 200, location
        assert read.json()["id"] == response.json()["id"]
        assert "key" not in read.json()


def test_a_plan_and_its_replay_have_a_location(client: TestClient) -> None:
    body = _plan_body(client)
    headers = {"Idempotency-Key": "job-1"}
    first = client.post("/v1/plans", json=body, headers=headers)
    assert first.status_code == 201, first.text
    assert first.headers["Location"] == f"/v1/plans/{first.json()['id']}"
    assert client.get(first.headers["Location"]).json() == first.json()
    replay = client.post("/v1/plans", json=body, headers=headers)
    assert replay.headers["Idempotent-Replayed"] == "true"
    assert replay.headers["Location"] == first.headers["Location"]


def test_an_unknown_key_id_is_not_found(client: TestClient) -> None:
    assert_problem(client.get("/v1/keys/nope"), 404, "key_not_found")


# -- gzip ------------------------------------------------------------------------------------


def test_large_answers_are_gzipped_when_the_client_accepts_it(
    client: TestClient, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="planner.access")
    plan = client.post("/v1/plans", json=_plan_body(client), headers=IDENTITY)
    route_url = f"{plan.headers['Location']}/route"
    plain = client.get(route_url, headers=IDENTITY)
    assert "content-encoding" not in plain.headers
    assert len(plain.content) > 20 * GZIP_MINIMUM_BYTES
    packed = client.get(route_url, headers={**GZIP, "X-Request-ID": "gzip-1"})
    assert packed.headers["content-encoding"] == "gzip"
    assert "Accept-Encoding" in packed.headers["vary"]
    assert packed.headers["x-request-id"] == "gzip-1"
    assert packed.headers["content-type"] == "application/geo+json"
    # httpx has already decompressed it: the same document, a fraction of the bytes on the wire
    assert packed.json() == plain.json()
    assert int(packed.headers["content-length"]) < len(plain.content) / 3
    logged = [json.loads(r.getMessage()) for r in caplog.records if r.name == "planner.access"]
    assert {"request_id": "gzip-1", "status": 200} in [
        {"request_id": line["request_id"], "status": line["status"]} for line in logged
    ]


def test_small_answers_are_not_compressed(client: TestClient) -> None:
    response = client.get("/healthz", headers=GZIP)
    assert "content-encoding" not in response.headers


def test_the_body_limit_still_refuses_with_gzip_accepted(
    make_client: Any,
) -> None:
    small = make_client(max_request_bytes=1000)
    response = small.post(
        "/v1/vehicles", content=b"{" + b" " * 5000 + b"}", headers={**GZIP, "X-Request-ID": "big"}
    )
    assert_problem(response, 413, "payload_too_large")
    assert response.headers["x-request-id"] == "big"
    compressible = small.post("/v1/cities", json={"name": "x" * 150}, headers=GZIP)
    assert compressible.status_code == 201


def test_gzip_streams_a_streamed_answer_chunk_by_chunk() -> None:
    """A streamed body leaves compressed piece by piece (each one decodable on arrival), not
    buffered whole: run the app's own middleware stack on a streaming endpoint."""
    app = create_app(Settings(database_url="sqlite://", log_requests=False))
    chunk = json.dumps([[24.93 + i * 1e-6, 60.17, 60.0] for i in range(500)]).encode()

    async def chunks() -> AsyncIterator[bytes]:
        for _ in range(4):
            yield chunk

    app.add_api_route("/streamed", lambda: StreamingResponse(chunks()), methods=["GET"])
    sent: list[Message] = []
    requests = [{"type": "http.request", "body": b"", "more_body": False}]

    async def receive() -> Message:
        if requests:
            return requests.pop()
        await asyncio.Event().wait()  # the client stays connected
        raise AssertionError("unreachable")

    async def send(message: Message) -> None:
        sent.append(message)

    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "GET",
        "scheme": "http",
        "path": "/streamed",
        "raw_path": b"/streamed",
        "query_string": b"",
        "root_path": "",
        "headers": [(b"accept-encoding", b"gzip"), (b"host", b"testserver")],
        "client": ("127.0.0.1", 1),
        "server": ("testserver", 80),
        "state": {},
    }
    asyncio.run(app(scope, receive, send))
    start = next(m for m in sent if m["type"] == "http.response.start")
    assert (b"content-encoding", b"gzip") in start["headers"]
    bodies = [m for m in sent if m["type"] == "http.response.body"]
    assert len(bodies) >= 4 and all(m.get("more_body") for m in bodies[:-1])
    decoder = zlib.decompressobj(16 + zlib.MAX_WBITS)
    assert decoder.decompress(bodies[0]["body"]) == chunk
    rest = b"".join(m["body"] for m in bodies[1:])
    assert decoder.decompress(rest) + decoder.flush() == chunk * 3
    assert gzip.decompress(b"".join(m["body"] for m in bodies)) == chunk * 4


# -- metrics ---------------------------------------------------------------------------------


def test_metrics_include_the_process_platform_and_gc_collectors(client: TestClient) -> None:
    text = client.get("/metrics").text
    for name in (
        "process_cpu_seconds_total",
        "process_resident_memory_bytes",
        "process_open_fds",
        "python_info{",
        "python_gc_objects_collected_total{",
        "python_gc_collections_total{",
        "planner_http_request_duration_seconds",
    ):
        assert name in text, name
